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
    "outside", "evaluated", "bound"}`` over the samples inside the model (all if ``include_outside``);
    ``bound`` is :func:`bound_quality` over the quiet ones of them (those passing the noise
    cut-offs; with ``samples`` and ``noisy_left_out`` counts), None for a model without a bound.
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
    # the bound is learned from, and promised for, samples that pass the noise cut-offs (the ones
    # a model is built from): a noisy sample's own noise is not the correction's residual
    quiet = s.quiet_mask()
    bound = None if model.bound is None else {
        **bound_quality(model, s.subset(quiet), pos_after[quiet] / 1000, np.radians(ori_after[quiet])),
        "samples": int(quiet.sum()), "noisy_left_out": int((~quiet).sum())}
    return {"bound": bound,
        "method": model.method, "error_frame": model.error_frame,
        "position_mm": {"before": summary(pos_before), "after": summary(pos_after)},
        "orientation_deg": {"before": summary(ori_before), "after": summary(ori_after)},
        "worse": {"position": int(worse_p.sum()), "orientation": int(worse_o.sum()),
                  "both": int((worse_p & worse_o).sum())},
        "inside": int(inside.sum()), "outside": int((~inside).sum()), "evaluated": int(use.sum()),
    }


def bound_quality(model: CorrectionModel, samples: SampleSet, pos_residual_m: np.ndarray,
                  ori_residual_rad: np.ndarray) -> dict:
    """How the model's 95 % bound did on these residuals: coverage (fraction within the
    bound), sharpness (median bound / median residual) and Spearman rank correlation of bound
    and residual, for position and orientation; plus the median bounds (mm, deg)."""
    from scipy.stats import spearmanr

    b_pos, b_ori = model.bound.predict(samples.tracker_position_m, samples.tracker_quat_wxyz)
    out = {}
    for name, b, r in (("position", b_pos, pos_residual_m), ("orientation", b_ori, ori_residual_rad)):
        n = len(r)
        out[name] = {"coverage": float(np.mean(r <= b)) if n else float("nan"),
                     "sharpness": float(np.median(b) / np.median(r)) if n and np.median(r) > 0 else float("nan"),
                     "spearman": float(spearmanr(b, r)[0]) if n > 2 else float("nan")}
    out["position"]["median_bound_mm"] = float(1000 * np.median(b_pos)) if len(b_pos) else float("nan")
    out["orientation"]["median_bound_deg"] = float(np.degrees(np.median(b_ori))) if len(b_ori) else float("nan")
    return out


def reduction_percent(result: dict, quantity: str, stat: str = "mean") -> float:
    """How much of the ``before`` error the correction removed, in percent."""
    before, after = result[quantity]["before"][stat], result[quantity]["after"][stat]
    return float(100.0 * (before - after) / before) if before > 0 else float("nan")
