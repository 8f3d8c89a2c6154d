"""The report's misregistration section: per-variant statistics, pose errors, throughput,
faults, the per-frame figures and example stills (the paper's Figure 2 analogue)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from arreg.calib.errors import InputError
from arreg.app.report import figures
from arreg.app.report import html as h
from arreg.app.report.faults_section import faults_section
from arreg.app.report.speed_section import speed_part
from arreg.app.pipeline.frames_csv import FrameTable

STILL_WIDTH_PX = 960


def _stat(v: dict, group: str, key: str):
    node = v.get(group, {})
    return node.get(key) if isinstance(node, dict) else None


# what each variant draws with (the pipeline's names, :mod:`arreg.app.pipeline.config`)
VARIANT_MEANING = {
    "raw": "the tracker's pose as measured",
    "raw+vision": "tracker position, landmark orientation (the paper's Figure 2a)",
    "lut": "the tracker's pose corrected by the paper's table",
    "lut+vision": "table-corrected position, landmark orientation (the paper's Figure 2b)",
    "vision": "the landmarks' pose alone (PnP)",
    "truth": "the simulator's true pose: what rendering and measuring alone leave",
}
ORIENTATION_AWARE = "orientation-aware table"

def variant_meaning(name: str) -> str:
    if name in VARIANT_MEANING:
        return VARIANT_MEANING[name]
    base, _, vision = name.partition("+")
    return (f"the {ORIENTATION_AWARE} ({base})" if base.startswith("orientation-") else base) + (
        ", landmark orientation" if vision else "")


def _pose_rows(variants: dict) -> list[list]:
    rows = []
    for name, v in variants.items():
        pose = v.get("pose")
        if not isinstance(pose, dict):
            continue
        p, o = pose.get("position_mm") or {}, pose.get("orientation_deg") or {}
        rows.append([h.name(name), p.get("mean"), p.get("median"), p.get("max"), o.get("mean"), o.get("median"),
                     o.get("max"), p.get("count")])
    return rows


def recording_part(root: Path, summary: dict, poster: bytes | None) -> str:
    """The comparison MP4 in a player (a file beside the report) and a link to the lossless MKV."""
    mp4, mkv = root / "pipeline" / "comparison.mp4", root / "pipeline" / "comparison.mkv"
    if not mp4.is_file():  # said only when the pipeline wrote one (a run may be made without recordings)
        return h.missing("no pipeline/comparison.mp4") if mp4.name in (summary.get("files") or {}) else ""
    lossless = (summary.get("recording") or {}).get("lossless")  # a variant's name, "grid", or absent
    what = None if lossless is None else "the same grid" if lossless == "grid" else f"the {lossless} variant alone"
    caption = ("The comparison recording: every variant side by side over the head trajectory (H.264, for viewing; "
               "opens beside report.html in the run folder)")
    return h.video("pipeline/comparison.mp4", caption, "pipeline/comparison.mkv" if mkv.is_file() else None,
                   poster=poster) + (h.note(f"The lossless FFV1 recording holds {what}, frame-exact for measuring.")
                                     if mkv.is_file() and what else "")


def registration_section(summary: dict | None, frames: dict[str, FrameTable] | None, stills: list[Path],
                         fig_dir: Path, throughput: dict | None = None, root: Path | None = None) -> str:
    if summary is None:
        return h.missing("no pipeline/registration.json: the see-through pipeline has not run in this directory")
    variants = summary["variants"]
    rows = [[h.name(name), h.Raw(h.esc(variant_meaning(name))),
             *(_stat(v, "pixels", k) for k in ("mean", "median", "max")), _stat(v, "mm", "mean"),
             _stat(v, "mm", "median"), _stat(v, "pixels", "count")]
            for name, v in variants.items()]
    size = summary.get("size")
    parts = [h.note("Misregistration (Bajura & Neumann): the displacement between drawn virtual features and their "
                    "real counterparts in the frame, at grid intersections and tag corners not used for the "
                    "correction" + (f", at {size[0]}x{size[1]} pixels" if isinstance(size, list) else "") + "."),
             h.note("Two kinds of median appear below. The table's medians are pooled: the median of every measured "
                    "feature of every frame. The figures' are per frame: each frame's own median, then their "
                    "distribution. The two differ when some frames have more features or larger errors than others."),
             h.table(["variant", "draws with", "mean (px)", "median (px, pooled)", "max (px)", "mean (mm)",
                      "median (mm, pooled)", "features measured"], rows, text_columns=(1,))]
    fixture = summary.get("fixture")  # registration.json before fixtures were recorded: the packaged board
    if isinstance(fixture, dict):
        tags = summary.get("config", {}).get("holdout_tags")
        held = ", ".join(map(str, tags)) if isinstance(tags, list) else "none"
        parts.append(h.note(f"Fixture: {fixture.get('file')} (sha256 {str(fixture.get('sha256'))[:12]}…); tags held "
                            f"out of the correction and measured: {held}."))
    pose = _pose_rows(variants)
    if pose:
        parts.append(h.note("The camera's pose error against the simulator's truth, per frame:"))
        parts.append(h.table(["variant", "position mean (mm)", "position median (mm)", "position max (mm)",
                              "orientation mean (deg)", "orientation median (deg)", "orientation max (deg)", "frames"],
                             pose))
    parts.append("<h3>Speed</h3>" + speed_part(summary, throughput))
    parts.append("<h3>Faults and gaps</h3>" + faults_section(summary, frames))
    stills_shown = example_stills(stills)
    poster = thumbnail(stills_shown[0], encoding=".jpg") if stills_shown else None
    if root is not None:
        parts.append("<h3>Recording and example frames</h3>" + recording_part(root, summary, poster))
    if frames:
        statuses = {v: {str(s): int(n) for s, n in zip(*np.unique(t.status, return_counts=True))}
                    for v, t in frames.items()}
        kinds = list(dict.fromkeys(k for c in statuses.values() for k in c))
        parts.append(h.note("Frames by status (ok: pose and features measured):"))
        parts.append(h.table(["variant", *kinds],
                             [[h.name(v), *(c.get(k, 0) for k in kinds)] for v, c in statuses.items()]))
        parts.append(h.image(figures.misregistration_histogram(frames, fig_dir / "misregistration_hist.png"),
                             "Per-frame median misregistration by variant (each frame's median; the legend's "
                             "median is the median of those, not the pooled median of the table)"))
        parts.append(h.image(figures.misregistration_over_time(frames, fig_dir / "misregistration_time.png"),
                             "Per-frame median misregistration over the head trajectory"))
    else:
        parts.append(h.missing("no pipeline/registration_frames.csv (per-frame errors)"))
    for still in stills_shown:
        parts.append(h.image_data(thumbnail(still), f"example frame: {still.name} (the paper's Figure 2 analogue)"))
    if not stills:
        parts.append(h.missing("no pipeline/stills/*.png"))
    return "".join(parts)


def example_stills(stills: list[Path]) -> list[Path]:
    """The side-by-side grids when the pipeline wrote them (one per chosen frame), else every still."""
    grids = [p for p in stills if "grid" in p.stem]
    return grids or stills


def thumbnail(path: Path, max_width: int = STILL_WIDTH_PX, encoding: str = ".png") -> bytes:
    """The PNG at ``path``, shrunk to ``max_width`` (area averaging) so the report stays small,
    encoded as ``encoding`` (``.jpg`` for the video's poster: a tenth of the PNG, and only a preview)."""
    import cv2

    image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if image is None:
        raise InputError(path, None, "not a readable PNG")
    if image.shape[1] > max_width:
        scale = max_width / image.shape[1]
        image = cv2.resize(image, (max_width, round(image.shape[0] * scale)), interpolation=cv2.INTER_AREA)
    if encoding == ".jpg" and image.ndim == 3 and image.shape[2] == 4:
        image = cv2.cvtColor(image, cv2.COLOR_BGRA2BGR)  # JPEG has no alpha
    ok, data = cv2.imencode(encoding, image)
    return data.tobytes()
