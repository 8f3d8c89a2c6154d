"""The report's misregistration section: per-variant statistics, pose errors, throughput,
faults, the per-frame figures and example stills (the paper's Figure 2 analogue)."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from arreg.calib.errors import InputError
from arreg.app.report import figures
from arreg.app.report import html as h
from arreg.app.report.faults_section import faults_section
from arreg.app.report.json_table import flatten
from arreg.app.pipeline.frames_csv import FrameTable

STILL_WIDTH_PX = 960


def _stat(v: dict, group: str, key: str):
    node = v.get(group, {})
    return node.get(key) if isinstance(node, dict) else None


def registration_section(summary: dict | None, frames: dict[str, FrameTable] | None, stills: list[Path],
                         fig_dir: Path) -> str:
    if summary is None:
        return h.missing("no pipeline/registration.json: the see-through pipeline has not run in this directory")
    variants = summary["variants"]
    rows = [[name, *(_stat(v, "pixels", k) for k in ("mean", "median", "max")), _stat(v, "mm", "mean"),
             _stat(v, "mm", "median")] for name, v in variants.items()]
    parts = [h.note("Misregistration (Bajura & Neumann): displacement between drawn virtual features and their real "
                    "counterparts in the frame, at grid intersections and tag corners not used for the correction. "
                    "Targets: lut+vision median <= 2 px at 640x480, raw an order of magnitude worse, lut between."),
             h.table(["variant", "px mean", "px median", "px max", "mm mean", "mm median"], rows)]
    fixture = summary.get("fixture")  # registration.json before fixtures were recorded: the packaged board
    if isinstance(fixture, dict):
        parts.append(h.note(f"Fixture: {fixture.get('file')} (sha256 {str(fixture.get('sha256'))[:12]}…, "
                            f"holdout tags {summary.get('config', {}).get('holdout_tags')})"))
    pose = {name: dict(flatten(v["pose"])) for name, v in variants.items() if isinstance(v.get("pose"), dict)}
    keys = list(dict.fromkeys(k for p in pose.values() for k in p))
    if keys:
        parts.append(h.note("Camera pose error against the simulator's truth:"))
        parts.append(h.table(["variant", *keys], [[name, *(p.get(k) for k in keys)] for name, p in pose.items()]))
    perf = [[k, summary[k]] for k in ("fps", "realtime_ratio", "latency_ms") if k in summary]
    if perf:
        parts.append(h.table(["throughput", "value"], perf))
    if "timing_ms" in summary:
        parts.append(h.table(["stage (ms per frame)", "value"], [[k, v] for k, v in flatten(summary["timing_ms"])]))
    parts.append(faults_section(summary, frames))
    if frames:
        statuses = {v: {s: int(n) for s, n in zip(*np.unique(t.status, return_counts=True))} for v, t in frames.items()}
        parts.append(h.note("Frame status counts: " + json.dumps(statuses)))
        parts.append(h.image(figures.misregistration_histogram(frames, fig_dir / "misregistration_hist.png"),
                             "Per-frame median misregistration by variant"))
        parts.append(h.image(figures.misregistration_over_time(frames, fig_dir / "misregistration_time.png"),
                             "Median misregistration over the head trajectory"))
    else:
        parts.append(h.missing("no pipeline/registration_frames.csv (per-frame errors)"))
    for still in example_stills(stills):
        parts.append(h.image_data(thumbnail(still), f"example frame: {still.name} (the paper's Figure 2 analogue)"))
    if not stills:
        parts.append(h.missing("no pipeline/stills/*.png"))
    return "".join(parts)


def example_stills(stills: list[Path]) -> list[Path]:
    """The side-by-side grids when the pipeline wrote them (one per chosen frame), else every still."""
    grids = [p for p in stills if "grid" in p.stem]
    return grids or stills


def thumbnail(path: Path, max_width: int = STILL_WIDTH_PX) -> bytes:
    """The PNG at ``path``, shrunk to ``max_width`` (area averaging) so the report stays small."""
    import cv2

    image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if image is None:
        raise InputError(path, None, "not a readable PNG")
    if image.shape[1] > max_width:
        scale = max_width / image.shape[1]
        image = cv2.resize(image, (max_width, round(image.shape[0] * scale)), interpolation=cv2.INTER_AREA)
    ok, data = cv2.imencode(".png", image)
    return data.tobytes()
