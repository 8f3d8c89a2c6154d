"""HTML sections about the loop, the camera, the see-through pipeline and provenance."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from arreg.calib.errors import InputError
from arreg.app.report import figures
from arreg.app.report import html as h
from arreg.app.report.faults_section import faults_section
from arreg.app.pipeline.frames_csv import FrameTable

STILL_WIDTH_PX = 960
SHORT_LIST = 6  # lists up to this long are shown inline; longer ones (matrices of stations) are elided


def _short(values) -> str | None:
    return "[" + ", ".join(f"{v:.4g}" for v in values) + "]" if isinstance(values, list) else None


def flatten(value, prefix: str = "") -> list[tuple[str, object]]:
    """Scalar leaves of a JSON value as ``(dotted.key, value)``; short lists as text."""
    if isinstance(value, dict):
        return [kv for k, v in value.items() for kv in flatten(v, f"{prefix}.{k}" if prefix else str(k))]
    if isinstance(value, list):
        if len(value) <= SHORT_LIST and all(isinstance(v, (int, float)) for v in value):
            return [(prefix, _short(value))]
        if all(isinstance(v, (int, float, list)) for v in value):
            return [(prefix, f"({len(value)} values)")]
        return [kv for i, v in enumerate(value) for kv in flatten(v, f"{prefix}[{i}]")]
    return [(prefix, value)]


def key_values(result: dict, digits: int = 4) -> str:
    return h.table(["quantity", "value"], [[k, v] for k, v in flatten(result)], digits=digits)


def loop_section(loop: dict | None) -> str:
    if loop is None:
        return h.missing("no loop/loop.json (transformation-loop calibration)")
    return (h.note("Auxiliary transforms of the transformation loop (paper §3.5), estimated from the collection's "
                   "poses nearest the transmitter, and their errors against the simulator's truth.")
            + key_values(loop))


def camera_section(intrinsics: dict | None, head_camera: dict | None) -> str:
    parts = []
    if intrinsics is None:
        parts.append(h.missing("no camera/intrinsics.json"))
    else:
        parts.append("<h3>Camera intrinsics</h3>" + intrinsics_body(intrinsics))
    if head_camera is None:
        parts.append(h.missing("no camera/head_camera.json (head-to-camera calibration and its consistency check)"))
    else:
        parts.append("<h3>Head-to-camera (cam2receiver) and its consistency check</h3>" + head_camera_body(head_camera))
    return "".join(parts)


INTRINSIC_ENTRIES = (("fx", 0, 0), ("fy", 1, 1), ("cx", 0, 2), ("cy", 1, 2))


def intrinsics_body(result: dict) -> str:
    """The intrinsics JSON (``arreg calibrate camera``): K entries with uncertainty beside the truth."""
    k, truth_k = _get(result, "K") or _get(result, "camera.K"), _get(result, "truth.camera.K")
    if not (isinstance(k, list) and len(k) == 3):
        return key_values(result)
    rows = [[name, k[i][j], _get(result, f"std.{name}"), truth_k[i][j] if isinstance(truth_k, list) else None]
            for name, i, j in INTRINSIC_ENTRIES]
    rows.append(["distortion", _short(_get(result, "dist")), None, _short(_get(result, "truth.camera.dist"))])
    focal = _get(result, "truth.focal_error_pct")
    return (h.note(f"{result.get('n_views', '?')} views, {result.get('n_points', '?')} corners, RMS reprojection "
                   f"{h.fmt(result.get('rms_px'), 3)} px, distortion model {result.get('dist_model', '?')}"
                   + (f"; focal length error {', '.join(f'{v:+.3f}' for v in focal)} % (target within 0.5 %)"
                      if isinstance(focal, list) else "") + ".")
            + h.table(["", "estimate (px)", "std (px)", "truth (px)"], rows, digits=3))


def _get(d: dict, dotted: str):
    for key in dotted.split("."):
        d = d.get(key) if isinstance(d, dict) else None
    return d


HEAD_CAMERA_ROWS = (
    ("rotation error vs truth (deg; target <= 0.3)", "truth.rotation_error_deg", "uncorrected.truth.rotation_error_deg"),
    ("translation error vs truth (mm; target <= 2)", "truth.translation_error_mm", "uncorrected.truth.translation_error_mm"),
    ("reprojection RMS (px)", "residuals.reprojection_rms_px", "uncorrected.residuals.reprojection_rms_px"),
    ("board consistency T·X·C spread, rotation RMS (deg)", "residuals.board_consistency.rotation_rms_deg",
     "uncorrected.residuals.board_consistency.rotation_rms_deg"),
    ("board consistency spread, translation RMS (mm)", "residuals.board_consistency.translation_rms_mm",
     "uncorrected.residuals.board_consistency.translation_rms_mm"),
    ("leave-one-out reprojection, median (px)", "residuals.leave_one_out_rms_px.median",
     "uncorrected.residuals.leave_one_out_rms_px.median"),
    ("tracker pose error at the stations, position (mm)", "tracker_error.position_mm_mean",
     "uncorrected.tracker_error.position_mm_mean"),
    ("tracker pose error at the stations, orientation (deg)", "tracker_error.orientation_deg_mean",
     "uncorrected.tracker_error.orientation_deg_mean"),
)


def head_camera_body(result: dict) -> str:
    """The head-camera JSON (``arreg calibrate head-camera``): errors, consistency, closed forms."""
    parts = [h.note(f"{result.get('stations', '?')} stations; best closed form {result.get('method', '?')}, refinement "
                    f"{result.get('refinement', '?')}. With the board fixed, transmitter -> receiver -> camera -> board "
                    "must be constant: its spread and the leave-one-out reprojection error are the check. The paper's "
                    "point: a better (LUT-corrected) tracker gives a better auxiliary calibration.")]
    parts.append(h.table(["", "LUT-corrected poses", "raw poses"],
                         [[label, _get(result, a), _get(result, b)] for label, a, b in HEAD_CAMERA_ROWS], digits=3))
    if result.get("warnings"):
        parts.append(h.note("Station warnings: " + "; ".join(map(str, result["warnings"]))))
    closed = result.get("closed_forms")
    if isinstance(closed, dict) and closed:
        parts.append(h.table(["closed form", "rms px", "rotation err deg", "translation err mm"],
                             [[name, _get(v, "rms_px"), _get(v, "rotation_error_deg"), _get(v, "translation_error_mm")]
                              for name, v in closed.items()], digits=3))
    cam2receiver = _get(result, "cam2receiver.position_m"), _get(result, "cam2receiver.euler_zyx_deg")
    if all(isinstance(v, list) for v in cam2receiver):
        parts.append(h.table(["cam2receiver", "value"], [["position (m)", str(cam2receiver[0])],
                                                         ["ZYX angles (deg)", str(cam2receiver[1])]], digits=4))
    return "".join(parts)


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


def targets_section(targets: dict) -> str:
    if not targets:
        return h.missing("no targets could be checked (no calibration or pipeline results)")
    return h.table(["target", "ours", "wanted", ""],
                   [[k, t["value"], t["target"], h.verdict(t["met"])] for k, t in targets.items()])


def provenance_section(prov: dict) -> str:
    parts = ["<h3>Software</h3>", h.table(["package", "version"], [[k, v] for k, v in prov["versions"].items()])]
    parts.append("<h3>Configuration and seeds</h3>")
    parts.append(h.preformatted(json.dumps(prov["config"], indent=2)) if prov["config"]
                 else h.missing("no demo.json (the run's settings)"))
    parts.append("<h3>Input files</h3>")
    parts.append(h.table(["file", "bytes", "sha256"], [[f["path"], f["bytes"], f["sha256"]] for f in prov["inputs"]]))
    return "".join(parts)
