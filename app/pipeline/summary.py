"""What a run measured, gathered frame by frame, and ``registration.json``, its summary.

``registration.json``::

    {"variants": {name: {"pixels": {"mean", "median", "max", "count"}, "mm": {...},
                         "pose": {"position_mm": {...}, "orientation_deg": {...}},
                         "frames": {"ok": n, "no_landmarks": n, ...}, "frames_measured": n}},
     "timing_ms": {"source", "detect", "detect_wait", "correct", "render", "readback",
                   "composite", "measure", "total", "record", "total_mean"},
     "fps", "realtime_ratio" (fps / 30), "latency_ms", "latency_ms_without_source", "overlap",
     "tracker_latency": {"used_s", "estimate", "true_s"}, "n_frames", "size", "files",
     "config", "faults" (:meth:`arreg.app.pipeline.faults.FaultMarker.summary`),
     "distortion_flag" (the dynamic-distortion flag's test, counts, and in simulation its
                        sensitivity / specificity / delay against the true error:
                        :meth:`arreg.app.pipeline.distortion_score.DistortionRecord.summary`),
     "tag_roi" (crops, whole_frame), "recording" (lossless, lossless_file)}

Pixel and millimetre statistics pool every measured feature of every frame; frames without a
pose or without features add nothing and are counted (``frames``, ``frames_measured``).
``fps`` = 1000 / mean ``total`` ms: the time the pipeline itself spends on a frame, without
the source's (a simulated camera's rendering; a real camera delivers frames for free) and the
recording's (optional). ``latency_ms`` = median time from a frame's arrival to its composited
output for the first variant with vision (or the first variant); with overlap it includes
taking the next frame from the source, which ``latency_ms_without_source`` leaves out.
"""
from __future__ import annotations

import math
from collections import Counter, defaultdict

import numpy as np

from arreg.app.pipeline.frame import FrameResult
from arreg.calib.registration_error import ErrorStats

REALTIME_FPS = 30.0


def _stats(values) -> dict:
    s = ErrorStats.of(values)
    return {"mean": s.mean, "median": s.median, "max": s.max, "count": s.count}


def _median_ms(seconds: list[float]) -> float:
    return 1000 * float(np.nanmedian(seconds)) if np.isfinite(seconds).any() else float("nan")


class RunSummary:
    """Per-variant errors and statuses, stage timings and latencies of the frames so far."""

    def __init__(self, variant_names: list[str]):
        self.names = list(variant_names)
        self.errors = defaultdict(lambda: defaultdict(list))
        self.statuses = defaultdict(Counter)
        self.timing = defaultdict(list)  # stage -> seconds per frame ("source", "record" added by the caller)
        self.latencies: list[float] = []
        self.latencies_without_source: list[float] = []

    def add(self, result: FrameResult) -> None:
        for k, v in result.stage_s.items():
            self.timing[k].append(v)
        self.latencies.append(result.latency_s)
        self.latencies_without_source.append(result.latency_s - result.latency_source_s)
        for r in result.rows:
            name = r["variant"]
            px, mm = result.errors[name]
            self.statuses[name][r["status"]] += 1
            e = self.errors[name]
            e["px"].append(px), e["mm"].append(mm)
            e["pos"].append(r["pos_err_mm"]), e["ori"].append(r["ori_err_deg"])
            e["measured"].append(len(px) > 0)

    @property
    def n_frames(self) -> int:
        return len(self.timing["total"])

    def variants(self) -> dict:
        out = {}
        for name in self.names:
            e = self.errors[name]
            px = np.concatenate(e["px"]) if e["px"] else np.zeros(0)
            mm = np.concatenate(e["mm"]) if e["mm"] else np.zeros(0)
            out[name] = {"pixels": _stats(px), "mm": _stats(mm),
                         "pose": {"position_mm": _stats(e["pos"]), "orientation_deg": _stats(e["ori"])},
                         "frames": dict(self.statuses[name]), "frames_measured": int(np.sum(e["measured"]))}
        return out

    def speed(self) -> dict:
        """``timing_ms``, ``fps``, ``realtime_ratio``, ``latency_ms``, ``latency_ms_without_source``."""
        ms = {k: 1000 * float(np.median(v)) for k, v in self.timing.items()}
        mean_total = 1000 * float(np.mean(self.timing["total"]))
        fps = 1000.0 / mean_total if mean_total > 0 else math.inf
        return {"timing_ms": {**ms, "total_mean": mean_total}, "fps": fps, "realtime_ratio": fps / REALTIME_FPS,
                "latency_ms": _median_ms(self.latencies),
                "latency_ms_without_source": _median_ms(self.latencies_without_source)}
