"""Before/after error statistics of a correction on test samples (paper §4.3, §4.4)."""
from __future__ import annotations

import numpy as np

from arreg.calib.correction.base import CorrectionModel
from arreg.calib.metrics import orientation_error_deg, position_error_m
from arreg.calib.samples import SampleSet


def summary(values: np.ndarray) -> dict[str, float]:
    """mean, median, p95, max of a 1-D array (NaN when empty)."""
    if len(values) == 0:
        return {k: float("nan") for k in ("mean", "median", "p95", "max")}
    return {"mean": float(np.mean(values)), "median": float(np.median(values)),
            "p95": float(np.percentile(values, 95)), "max": float(np.max(values))}


def evaluate(model: CorrectionModel, samples: SampleSet, include_outside: bool = False) -> dict:
    """Errors of the measured and the corrected poses against truth.

    Returns ``{"position_mm": {"before": {mean, median, p95, max}, "after": {...}},
    "orientation_deg": {...}, "worse": {"position", "orientation", "both"}, "inside",
    "outside", "evaluated"}`` over the samples inside the model (all if ``include_outside``).
    """
    inside = model.inside(samples.tracker_position_m)
    use = np.ones(len(samples), bool) if include_outside else inside
    s = samples.subset(use)
    p, q = model.correct(s.tracker_position_m, s.tracker_quat_wxyz)
    pos_before = 1000 * position_error_m(s.tracker_position_m, s.truth_position_m)
    pos_after = 1000 * position_error_m(p, s.truth_position_m)
    ori_before = orientation_error_deg(s.tracker_quat_wxyz, s.truth_quat_wxyz)
    ori_after = orientation_error_deg(q, s.truth_quat_wxyz)
    worse_p, worse_o = pos_after > pos_before, ori_after > ori_before
    return {
        "method": model.method, "error_frame": model.error_frame,
        "position_mm": {"before": summary(pos_before), "after": summary(pos_after)},
        "orientation_deg": {"before": summary(ori_before), "after": summary(ori_after)},
        "worse": {"position": int(worse_p.sum()), "orientation": int(worse_o.sum()),
                  "both": int((worse_p & worse_o).sum())},
        "inside": int(inside.sum()), "outside": int((~inside).sum()), "evaluated": int(use.sum()),
    }


def reduction_percent(result: dict, quantity: str, stat: str = "mean") -> float:
    """How much of the ``before`` error the correction removed, in percent."""
    before, after = result[quantity]["before"][stat], result[quantity]["after"][stat]
    return float(100.0 * (before - after) / before) if before > 0 else float("nan")
