"""The project's targets, checked against a run's metrics.

Each target has a stable key (``metrics.json``'s ``targets.<key>``, never renamed within the
schema) and a name saying what it measures, which the report's table shows.
"""
from __future__ import annotations

from arreg.app.report.metrics import get

MEDIAN_PX = "pixels.median"
REALTIME_RATIO_TARGET = 2.0  # lut+vision at twice a 30 fps camera: room for the display and the OS
# targets whose figure is a speed: on a busy machine a shortfall is the machine's, not the code's
LOAD_SENSITIVE = {"pipeline_realtime_ratio": "pipeline.throughput.lut+vision.load"}

# metrics.json key -> what the target measures (the report's targets table)
MEASURES = {
    "position_reduction_percent": "position error removed by the paper's table, independent test sets (% of the mean)",
    "orientation_reduction_percent": "orientation error removed by the paper's table, independent test sets "
                                     "(% of the mean)",
    "corrected_lab_better_than_outdoors": "corrected lab tracker more accurate than the uncorrected one outdoors",
    "lut+vision_median_px": "median misregistration, table + landmark correction (px)",
    "raw_over_lut+vision_median": "median misregistration uncorrected over table + landmark correction",
    "lut_between_raw_and_lut+vision": "table alone lies between uncorrected and table + landmark correction",
    "head_camera_rotation_error_deg": "head-to-camera rotation error against the truth (deg)",
    "head_camera_translation_error_mm": "head-to-camera translation error against the truth (mm)",
    "pipeline_realtime_ratio": "see-through pipeline throughput, table + landmark correction (x a 30 fps source)",
    "bound_coverage_position_percent": "95 % bound coverage, position: held-out readings within their bound (%)",
    "bound_coverage_orientation_percent": "95 % bound coverage, orientation: held-out readings within their bound (%)",
    "bound_sharpness_position": "95 % bound sharpness, position: median bound over median actual residual",
    "bound_spearman_position": "95 % bound ranks the errors, position: Spearman of bound and actual residual",
    "drift_check_flags_cart_lab": "drift check flags the cart lab (a fresh session from unc-lab-cart)",
    "drift_check_passes_unchanged_lab": "drift check passes the unchanged lab (a fresh session from unc-lab)",
    "distortion_flag_sensitivity_percent": "distortion flag sensitivity: frames with a true error above 5 mm flagged (%)",
    "distortion_flag_specificity_percent": "distortion flag specificity: frames with a true error of at most 5 mm not "
                                           "flagged (%)",
    "distortion_flag_frames_late_max": "distortion flag delay: most frames from a 5 mm crossing to its first flag",
    "orientation_split_position_ratio": "orientation split (test orientations at least 40 deg from every training one): "
                                        "best method's position error over the 3D table's (x)",
    "orientation_split_orientation_ratio": "orientation split: best method's orientation error over the 3D table's (x)",
}


def _best_split_ratio(metrics: dict, key: str):
    """The least ``key`` (position_vs_reference, orientation_vs_reference) of the methods besides
    lut on the orientation split (metrics ``orientation.splits.orientation``), or None."""
    rows = get(metrics, "orientation.splits.orientation") or {}
    values = [r.get(key) for m, r in rows.items() if m != "lut" and isinstance(r, dict) and r.get(key) is not None]
    return min(values) if values else None


def _ratio(a, b):
    return None if a is None or b is None or b == 0 else a / b


def _first(*values):
    return next((v for v in values if v is not None), None)


def _percent(v):
    return None if v is None else 100.0 * v


def check_targets(metrics: dict) -> dict[str, dict]:
    """``{name: {"value", "target", "met", "verdict"}}`` for every target whose inputs exist.

    ``met`` is None and ``verdict`` ``"not judged: machine busy (load L on N cores)"`` for a
    load-sensitive target short of its goal on a machine the demo found busy twice
    (:mod:`arreg.app.demo.load`); such a target also carries ``load`` (the 1-minute load judged)."""
    reg = metrics.get("registration", {})
    hybrid = get(reg, f"lut+vision.{MEDIAN_PX}")
    raw = get(reg, f"raw.{MEDIAN_PX}")
    lut = get(reg, f"lut.{MEDIAN_PX}")
    rows = {
        "position_reduction_percent": (get(metrics, "calibration.reduction_percent.position"), ">= 75 (paper 78.6)",
                                       lambda v: v >= 75),
        "orientation_reduction_percent": (get(metrics, "calibration.reduction_percent.orientation"),
                                          ">= 40 (paper 40.1)", lambda v: v >= 40),
        "corrected_lab_better_than_outdoors": (get(metrics, "outdoors.corrected_lab_better_than_outdoors"),
                                               "true (paper: true)", lambda v: v is True),
        "lut+vision_median_px": (hybrid, "<= 2 px at 640x480", lambda v: v <= 2.0),
        "raw_over_lut+vision_median": (_ratio(raw, hybrid), ">= 10 (an order of magnitude)", lambda v: v >= 10),
        "lut_between_raw_and_lut+vision": (None if None in (raw, lut, hybrid) else bool(hybrid < lut < raw),
                                           "raw > lut > lut+vision", lambda v: v is True),
        "head_camera_rotation_error_deg": (get(metrics, "head_camera.truth.rotation_error_deg"), "<= 0.3 deg",
                                           lambda v: v <= 0.3),
        "head_camera_translation_error_mm": (get(metrics, "head_camera.truth.translation_error_mm"), "<= 2 mm",
                                             lambda v: v <= 2.0),
        # lut+vision alone with rendering and measurement (the demo's throughput step): the live
        # path's speed; a run without that step is judged by its own pipeline run
        "pipeline_realtime_ratio": (_first(get(metrics, "pipeline.throughput.lut+vision.realtime_ratio"),
                                           get(metrics, "pipeline.realtime_ratio")),
                                    ">= 2 x 30 fps (lut+vision alone)", lambda v: v >= REALTIME_RATIO_TARGET),
        # the demo's trust step: the lut model's bound, drift check and distortion flag
        "bound_coverage_position_percent": (_percent(get(metrics, "trust.coverage.pooled.position.coverage")),
                                            "93-97 %", lambda v: 93 <= v <= 97),
        "bound_coverage_orientation_percent": (_percent(get(metrics, "trust.coverage.pooled.orientation.coverage")),
                                               "93-97 %", lambda v: 93 <= v <= 97),
        "bound_sharpness_position": (get(metrics, "trust.coverage.pooled.position.sharpness"), "<= 2",
                                     lambda v: v <= 2),
        "bound_spearman_position": (get(metrics, "trust.coverage.pooled.position.spearman"), ">= 0.5",
                                    lambda v: v >= 0.5),
        "drift_check_flags_cart_lab": (get(metrics, "trust.drift.unc-lab-cart.verdict"), "recalibrate",
                                       lambda v: v == "recalibrate"),
        "drift_check_passes_unchanged_lab": (get(metrics, "trust.drift.unc-lab.verdict"), "valid",
                                             lambda v: v == "valid"),
        "distortion_flag_sensitivity_percent": (_percent(get(metrics, "trust.distortion_flag.truth.sensitivity")),
                                                ">= 90 %", lambda v: v >= 90),
        "distortion_flag_specificity_percent": (_percent(get(metrics, "trust.distortion_flag.truth.specificity")),
                                                ">= 90 %", lambda v: v >= 90),
        "distortion_flag_frames_late_max": (get(metrics, "trust.distortion_flag.truth.frames_late_max"),
                                            "<= 1 frame", lambda v: v <= 1),
        # issue 17: corrections that hold for orientations never seen in training
        "orientation_split_position_ratio": (_best_split_ratio(metrics, "position_vs_reference"), "<= 0.5",
                                             lambda v: v <= 0.5),
        "orientation_split_orientation_ratio": (_best_split_ratio(metrics, "orientation_vs_reference"), "<= 0.3",
                                                lambda v: v <= 0.3),
    }
    out = {name: {"value": value, "target": target, "met": bool(test(value))}
           for name, (value, target, test) in rows.items() if value is not None}
    for name, t in out.items():
        t["verdict"] = "met" if t["met"] else "not met"
        load = get(metrics, LOAD_SENSITIVE[name]) if name in LOAD_SENSITIVE else None
        if isinstance(load, dict):
            t["load"] = load.get("load_1min")
            if load.get("busy") and not t["met"]:  # a met target stays met: a busy machine only slows
                t["met"] = None
                t["verdict"] = f"not judged: machine busy (load {load['load_1min']:.2f} on {load['cores']} cores)"
    return out
