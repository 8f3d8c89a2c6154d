"""The report's speed table: the measurement run's frames per second beside the throughput step's,
and the sentence that says which figure the real-time target judges (and under what load)."""
from __future__ import annotations

from arreg.app.report import html as h

# the pipeline's per-frame stages (registration.json ``timing_ms``), in words
STAGE_NAMES = {"source": "camera frame and tracker reading (simulated)", "detect": "landmark detection",
               "detect_wait": "waiting for detection (overlapped)", "correct": "pose correction",
               "render": "rendering the overlay", "readback": "GPU read-back", "composite": "compositing",
               "measure": "measuring misregistration", "record": "writing the recordings",
               "total": "total per frame (median)", "total_mean": "total per frame (mean)"}


def speed_part(summary: dict, throughput: dict | None) -> str:
    """The measurement run's speed beside the throughput step's, with the sentence that tells them apart."""
    n = len(summary["variants"])
    rows = [[f"this run: all {n} variants on every frame, plus the recordings", summary.get("fps"),
             summary.get("realtime_ratio"), summary.get("latency_ms"), "—"]]
    alone = (throughput or {}).get("lut+vision")
    text = (f"This run drew all {n} variants on every frame and wrote the recordings, so its "
            f"{h.fmt(summary.get('fps'), 1)} fps is not the live path's speed.")
    if isinstance(alone, dict):
        load = alone.get("load") or {}
        judged = load.get("load_1min")
        rows.append(["throughput step: lut+vision alone, no recording", alone.get("fps"), alone.get("realtime_ratio"),
                     alone.get("latency_ms"), "—" if judged is None else f"{judged:.2f} on {load.get('cores')} cores"
                     + (" (busy)" if load.get("busy") else "")])
        attempts = load.get("attempts") or []
        text += (f" The throughput step ran lut+vision alone, as a headset would: its {h.fmt(alone.get('fps'), 1)} fps "
                 f"({h.fmt(alone.get('realtime_ratio'))} x real time) is the figure the real-time target judges"
                 + (", measured twice because the machine was busy the first time" if len(attempts) > 1 else "")
                 + ".")
    parts = [h.note(text), h.table(["run", "frames per second", "x real time (30 fps)", "latency (ms, median)",
                                    "1-minute load (judged)"], rows, digits=2)]
    timing = summary.get("timing_ms")
    if isinstance(timing, dict):
        alone_t = alone.get("timing_ms", {}) if isinstance(alone, dict) else {}
        parts.append(h.table(["stage", "this run (ms per frame)", "throughput step (ms per frame)"],
                             [[STAGE_NAMES.get(k, k.replace("_", " ")), v, alone_t.get(k)] for k, v in timing.items()
                              if isinstance(v, (int, float))], digits=1))
    return "".join(parts)
