"""The report's "faults and gaps" table: what the pipeline marked instead of measuring
(``registration.json`` ``faults``, per-frame ``flags``; :mod:`arreg.app.pipeline.faults`)."""
from __future__ import annotations

from arreg.app.report import html as h
from arreg.app.report.json_table import human_key
from arreg.app.pipeline.frames_csv import FrameTable

MEANING = {
    "frame_gap": "frames dropped before this one (frame-time gap > 1.5 intervals)",
    "dropout": "tracker records around the frame's time too far apart: no pose",
    "no_tracker_data": "frame time outside the tracker log's span: no pose",
    "outside_table": "reading outside the correction table's volume: no corrected pose",
    "no_landmarks": "no usable landmark: hybrid keeps the tracker orientation, vision/PnP give no pose",
    "distortion": "corrected tracker and landmark pose disagree by more than the tracker's 95 % bound plus the "
                  "landmark pose's 95 % radius: the field changed since the model was built (a metal object moved in)",
}


def _frames_with_flag(frames: dict[str, FrameTable] | None, kind: str) -> str:
    """Frame indices (first ten) carrying ``kind`` in any variant's rows (the flags are per frame)."""
    tables = [t for t in (frames or {}).values() if t.flags is not None]
    if not tables:
        return "—"
    idx = sorted({int(f) for t in tables for f, fl in zip(t["frame"], t.flags) if kind in fl.split(";")})
    return ", ".join(map(str, idx[:10])) + (" …" if len(idx) > 10 else "") if idx else "none"


def faults_section(summary: dict, frames: dict[str, FrameTable] | None) -> str:
    faults = summary.get("faults")
    if not isinstance(faults, dict):
        return h.missing("no faults in registration.json (a run written before fault marking)")
    flagged = faults.get("frames_flagged", {})
    rows = [[kind, flagged.get(kind), _frames_with_flag(frames, kind), MEANING.get(kind, "")] for kind in flagged]
    parts = [h.note(f"{faults.get('frames_in')} frames in, {faults.get('frames_clean')} clean, "
                    f"about {faults.get('frames_dropped')} dropped before reaching the pipeline. Frames without "
                    "a pose or without measured features are excluded from the statistics above and counted here."),
             h.table(["fault", "frames", "which (first 10)", "meaning"], rows, text_columns=(3,))]
    extra = []
    for group in ("tracker", "video"):
        node = faults.get(group)
        if isinstance(node, dict):
            extra += [[human_key(f"{group}.{k}"), v] for k, v in node.items()]
    excluded = [[f"{name}: frames measured / in", f"{v.get('frames_measured')} / {sum(v.get('frames', {}).values())}"]
                for name, v in summary["variants"].items() if "frames_measured" in v]
    if extra or excluded:
        parts.append(h.table(["input", "value"], extra + excluded, digits=3))
    return "".join(parts)
