"""The report's camera section: intrinsics beside the truth, head-to-camera and its checks."""
from __future__ import annotations

from arreg.app.report import html as h
from arreg.app.report.json_table import key_values, short_list
from arreg.app.report.metrics import get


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
    k, truth_k = get(result, "K") or get(result, "camera.K"), get(result, "truth.camera.K")
    if not (isinstance(k, list) and len(k) == 3):
        return key_values(result)
    rows = [[name, k[i][j], get(result, f"std.{name}"), truth_k[i][j] if isinstance(truth_k, list) else None]
            for name, i, j in INTRINSIC_ENTRIES]
    rows.append(["distortion", short_list(get(result, "dist")), None, short_list(get(result, "truth.camera.dist"))])
    focal = get(result, "truth.focal_error_pct")
    return (h.note(f"{result.get('n_views', '?')} views, {result.get('n_points', '?')} corners, RMS reprojection "
                   f"{h.fmt(result.get('rms_px'), 3)} px, distortion model {result.get('dist_model', '?')}"
                   + (f"; focal length error {', '.join(f'{v:+.3f}' for v in focal)} % (target within 0.5 %)"
                      if isinstance(focal, list) else "") + ".")
            + h.table(["", "estimate (px)", "std (px)", "truth (px)"], rows, digits=3))


HEAD_CAMERA_ROWS = (
    ("rotation error vs truth (deg; target ≤ 0.3)", "truth.rotation_error_deg", "uncorrected.truth.rotation_error_deg"),
    ("translation error vs truth (mm; target ≤ 2)", "truth.translation_error_mm", "uncorrected.truth.translation_error_mm"),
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
                         [[label, get(result, a), get(result, b)] for label, a, b in HEAD_CAMERA_ROWS], digits=3))
    if result.get("warnings"):
        parts.append(h.note("Station warnings: " + "; ".join(map(str, result["warnings"]))))
    closed = result.get("closed_forms")
    if isinstance(closed, dict) and closed:
        parts.append(h.table(["closed form", "rms px", "rotation err deg", "translation err mm"],
                             [[name, get(v, "rms_px"), get(v, "rotation_error_deg"), get(v, "translation_error_mm")]
                              for name, v in closed.items()], digits=3))
    cam2receiver = get(result, "cam2receiver.position_m"), get(result, "cam2receiver.euler_zyx_deg")
    if all(isinstance(v, list) for v in cam2receiver):
        parts.append(h.table(["cam2receiver", "value"], [["position (m)", h.fmt(cam2receiver[0], 4)],
                                                         ["ZYX angles (deg)", h.fmt(cam2receiver[1], 2)]]))
    return "".join(parts)
