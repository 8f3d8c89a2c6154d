"""Learning a model's :class:`~arreg.calib.correction.error_bound.ErrorBound` from the residuals
it did not see.

1. **Out-of-fold residuals.** The quiet training samples are split into spatially blocked folds
   (:func:`~arreg.calib.correction.folds.spatial_folds`); the method is refitted without each
   fold and corrects that fold's samples. Each residual comes with the features a reading there
   has *relative to the samples the fold model was fitted on*: distance to the k-th nearest
   of them, their mean noise (the SampleSet's noise columns), distance from the transmitter,
   and the receiver's orientation.
2. **Scale model.** ``log |residual|`` is regressed on those features by least squares (ridge
   on the orientation terms). Because a fold model's holes make its features larger too, the
   regression maps "far from samples" to "large error" on the data's own terms; the full
   model's features are then smaller where it has samples, and so is its bound.
3. **Split-conformal quantile** of ``|residual| / scale`` at 95 %, with the finite-sample
   rank ``ceil((n + 1) 0.95)``. The features also include the out-of-fold residuals of the
   neighbouring samples (Gaussian-weighted mean log norm) and whether the model calls the place
   outside its calibrated data.

Cross-validation still overstates the full model's error: the fold models see 80 % of the data.
A learning-curve factor corrects the quantile: three folds are predicted once more from 60 %
of the data, ``log error`` is taken as linear in ``log data`` and extrapolated from 80 % to all
of it (clipped to [0.5, 1]). 0.1 m blocks are about the samples' spacing in the simulated lab,
so a test sample's nearest neighbours go without emptying the neighbourhood. Beyond the
nearest-sample distances CV saw, the bound grows at least as ``d_k**2``. The coverage measured on
independent simulated test sets, and where it does not hold (far outside the sampled volume), is
in ``benchmarks/RESULTS.md`` ("Error bound").
"""
from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

from arreg.calib import rotations as rot
from arreg.calib.correction.error_bound import CALIBRATION_KEYS, ErrorBound, orientation_features
from arreg.calib.correction.folds import spatial_folds
from arreg.calib.correction.orientation_error import orientation_error
from arreg.calib.samples import SampleSet

COVERAGE = 0.95
FOLDS = 5
BLOCK_M = 0.1
NEIGHBOURS = 8
GRID_MARGIN_M = 0.1
GRID_RESOLUTION_M = 0.05
MAX_GRID_POINTS = 250_000
MAX_CALIBRATION_ROWS = 4000
ORIENTATION_RIDGE = 1.0  # on standardised features: keeps 18 orientation weights from chasing noise
FLOOR = 1e-6  # residual norms (m, rad) below this count as this (log of 0)
LEARNING_CURVE_FOLDS = 3  # folds refitted once more without a second fold, for the learning-curve factor
MIN_FACTOR = 0.5
# Beyond the nearest-sample distances cross-validation saw (its 95th percentile), the bound grows
# like d_k ** EXTRAPOLATION_POWER at least: a table extrapolated by its nearest values is off by
# the field's change over the distance, whose gradient itself grows away from the data.
EXTRAPOLATION_POWER = 2.0
SPREAD_NEIGHBOURS = 32
SPREAD_SIGMA_M = 0.1


def local_spread(tree: cKDTree, log_norm: np.ndarray, p: np.ndarray, exclude_self: bool) -> np.ndarray:
    """(N,) Gaussian-weighted mean of the out-of-fold log residual norms of the samples near
    ``p`` (their own left out when ``p`` are the samples themselves)."""
    k = min(SPREAD_NEIGHBOURS + int(exclude_self), len(log_norm))
    d, idx = tree.query(p, k=k)
    if exclude_self:
        d, idx = d[:, 1:], idx[:, 1:]
    w = np.exp(-0.5 * (d / SPREAD_SIGMA_M) ** 2) + 1e-12
    return (w * log_norm[idx]).sum(axis=1) / w.sum(axis=1)


class _Neighbourhood:
    """Features of positions relative to reference samples (positions and noise columns)."""

    def __init__(self, positions_m: np.ndarray, noise_pos_m: np.ndarray, noise_ori: np.ndarray):
        self.tree = cKDTree(positions_m)
        self.k = min(NEIGHBOURS, len(positions_m))
        self.log_noise = np.stack([np.log(np.maximum(noise_pos_m, FLOOR)), np.log(np.maximum(noise_ori, FLOOR))], 1)

    def features(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N, 3) position features each for the position and the orientation scale:
        [log d_k, log local noise, log |p|]."""
        d, idx = self.tree.query(p, k=self.k)
        d, idx = d.reshape(len(p), -1), idx.reshape(len(p), -1)
        log_dk = np.log(np.maximum(d[:, -1], 1e-4))
        noise = self.log_noise[idx].mean(axis=1)
        log_r = np.log(np.maximum(np.linalg.norm(p, axis=1), 0.05))
        return (np.stack([log_dk, noise[:, 0], log_r], 1), np.stack([log_dk, noise[:, 1], log_r], 1))


def _with_outside(features: tuple[np.ndarray, np.ndarray], model, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The features with a last column: 1 where ``model`` says ``p`` is outside its calibrated data."""
    out = (~model.inside(p)).astype(float)[:, None]
    return tuple(np.concatenate([f, out], axis=1) for f in features)


def _residuals(model, p, q, true_p, true_q) -> tuple[np.ndarray, np.ndarray]:
    """true - corrected position (N, 3) m and the world-side rotation vector (N, 3) rad that
    turns the corrected rotation into the true one."""
    pc, qc = model.correct(p, q)
    return true_p - pc, rot.rotvec_from_quat(orientation_error(qc, true_q, "world"))


def _fit_log_scale(x_pos: np.ndarray, x_ori: np.ndarray, log_norm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least squares ``log_norm ~ b0 + b·x_pos + c·x_ori``, ridge on c; returns (b0, b) and c."""
    xs = np.concatenate([x_pos, x_ori], axis=1)
    mu, sd = xs.mean(axis=0), xs.std(axis=0)
    sd[sd < 1e-9] = np.inf  # constant feature (e.g. synthetic noise): weight 0
    z = np.concatenate([np.ones((len(xs), 1)), (xs - mu) / sd], axis=1)
    penalty = np.zeros(z.shape[1])
    penalty[1 + x_pos.shape[1]:] = ORIENTATION_RIDGE * len(xs) / 100.0
    w = np.linalg.solve(z.T @ z + np.diag(penalty + 1e-9), z.T @ log_norm)
    coef = w[1:] / sd
    intercept = w[0] - coef @ mu
    return np.concatenate([[intercept], coef[:x_pos.shape[1]]]), coef[x_pos.shape[1]:]


def _conformal_quantile(ratio: np.ndarray, coverage: float = COVERAGE) -> float:
    n = len(ratio)
    rank = min(n, math.ceil((n + 1) * coverage))
    return float(np.sort(ratio)[rank - 1])


def _grid(positions_m: np.ndarray) -> tuple[np.ndarray, float, tuple[int, int, int]]:
    lo = positions_m.min(axis=0) - GRID_MARGIN_M
    hi = positions_m.max(axis=0) + GRID_MARGIN_M
    res = GRID_RESOLUTION_M
    while np.prod(np.floor((hi - lo) / res) + 2) > MAX_GRID_POINTS:
        res *= 1.25
    shape = tuple(int(v) for v in np.floor((hi - lo) / res).astype(int) + 2)
    return lo, res, shape


def fit_bound(cls, model, samples: SampleSet, data, metadata: dict, params: dict, *, folds: int = FOLDS,
              block_m: float | None = None, seed: int = 0, on_fold=None) -> ErrorBound:
    """The bound of ``model``, of method ``cls`` fitted with ``params`` to the quiet ``samples``
    (whose :class:`~arreg.calib.correction.base.TrainingData` is ``data``).

    ``on_fold(i, folds)`` is called after each fold model (progress). Fewer occupied blocks than
    folds: the blocks are halved until there are enough (tiny data sets).
    """
    block_m = BLOCK_M if block_m is None else float(block_m)
    p, q = data.measured_position_m, data.measured_quat_wxyz
    true_p, true_q = samples.truth_position_m, samples.truth_quat_wxyz
    while True:
        try:
            fold = spatial_folds(p, folds, block_m, seed)
            break
        except ValueError:
            if block_m < 1e-3:
                raise
            block_m /= 2
    n = len(p)
    res_p, res_o = np.zeros((n, 3)), np.zeros((n, 3))
    x_pos, x_ori = np.zeros((n, 4)), np.zeros((n, 4))
    for f in range(folds):
        test, train = fold == f, fold != f
        sub = type(data)(p[train], q[train], data.position_delta_m[train], data.error_quat_wxyz[train],
                           data.error_frame)
        fold_model = cls.fit(sub, dict(metadata), **params)
        res_p[test], res_o[test] = _residuals(fold_model, p[test], q[test], true_p[test], true_q[test])
        hood = _Neighbourhood(p[train], samples.tracker_noise_pos_m[train], samples.tracker_noise_ori[train])
        x_pos[test], x_ori[test] = _with_outside(hood.features(p[test]), fold_model, p[test])
        if on_fold is not None:
            on_fold(f + 1, folds + LEARNING_CURVE_FOLDS)
    feats = orientation_features(q)
    norm_p = np.maximum(np.linalg.norm(res_p, axis=1), FLOOR)
    norm_o = np.maximum(np.linalg.norm(res_o, axis=1), FLOOR)
    # learning curve: the same samples predicted from (K-2)/K of the data; log error taken as
    # linear in log(data), extrapolated from (K-1)/K to all of it
    d_p, d_o = [], []
    for f in range(min(LEARNING_CURVE_FOLDS, folds) if folds > 2 else 0):
        test, train = fold == f, (fold != f) & (fold != (f + 1) % folds)
        sub = type(data)(p[train], q[train], data.position_delta_m[train], data.error_quat_wxyz[train],
                         data.error_frame)
        rp2, ro2 = _residuals(cls.fit(sub, dict(metadata), **params), p[test], q[test], true_p[test], true_q[test])
        d_p.append(np.log(np.maximum(np.linalg.norm(rp2, axis=1), FLOOR)) - np.log(norm_p[test]))
        d_o.append(np.log(np.maximum(np.linalg.norm(ro2, axis=1), FLOOR)) - np.log(norm_o[test]))
        if on_fold is not None:
            on_fold(folds + f + 1, folds + LEARNING_CURVE_FOLDS)
    exponent = math.log(folds / (folds - 1)) / math.log((folds - 1) / (folds - 2)) if folds > 2 else 0.0
    factor = [float(np.clip(math.exp(-exponent * float(np.median(np.concatenate(d)))), MIN_FACTOR, 1.0))
              if d else 1.0 for d in (d_p, d_o)]
    tree = cKDTree(p)
    x_pos = np.concatenate([x_pos, local_spread(tree, np.log(norm_p), p, True)[:, None]], axis=1)
    x_ori = np.concatenate([x_ori, local_spread(tree, np.log(norm_o), p, True)[:, None]], axis=1)
    beta_p, coef_p = _fit_log_scale(x_pos, feats, np.log(norm_p))
    beta_o, coef_o = _fit_log_scale(x_ori, feats, np.log(norm_o))
    scale_p = np.exp(beta_p[0] + x_pos @ beta_p[1:] + feats @ coef_p)
    scale_o = np.exp(beta_o[0] + x_ori @ beta_o[1:] + feats @ coef_o)
    ratio_p, ratio_o = norm_p / scale_p, norm_o / scale_o
    cv_q_p, cv_q_o = _conformal_quantile(ratio_p), _conformal_quantile(ratio_o)
    q_p, q_o = cv_q_p * factor[0], cv_q_o * factor[1]
    # coverage in CV, cross-fitted: each fold's residuals against the quantile of the others
    cov_p, cov_o = np.zeros(n, bool), np.zeros(n, bool)
    for f in range(folds):
        t = fold == f
        cov_p[t] = ratio_p[t] <= _conformal_quantile(ratio_p[~t])
        cov_o[t] = ratio_o[t] <= _conformal_quantile(ratio_o[~t])
    # the full model's features on a grid over the data (and a margin)
    origin, res, shape = _grid(p)
    axes = [origin[k] + res * np.arange(shape[k]) for k in range(3)]
    nodes = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    full = _Neighbourhood(p, samples.tracker_noise_pos_m, samples.tracker_noise_ori)
    g_pos, g_ori = _with_outside(full.features(nodes), model, nodes)
    g_pos = np.concatenate([g_pos, local_spread(tree, np.log(norm_p), nodes, False)[:, None]], axis=1)
    g_ori = np.concatenate([g_ori, local_spread(tree, np.log(norm_o), nodes, False)[:, None]], axis=1)
    seen = float(np.percentile(x_pos[:, 0], 95))  # log d_k
    beyond = np.maximum(g_pos[:, 0] - seen, 0.0)
    slopes = [max(EXTRAPOLATION_POWER, b[1]) for b in (beta_p, beta_o)]
    log_pos_grid = (beta_p[0] + g_pos @ beta_p[1:] + (slopes[0] - beta_p[1]) * beyond).reshape(shape)
    log_ori_grid = (beta_o[0] + g_ori @ beta_o[1:] + (slopes[1] - beta_o[1]) * beyond).reshape(shape)
    # beyond the grid, d_k grows like the distance outside: widen like the d_k term, at least linearly
    edge = np.exp(np.median(g_pos[:, 0].reshape(shape)[[0, -1]]))
    keep = np.random.default_rng(seed).permutation(n)[:MAX_CALIBRATION_ROWS] if n > MAX_CALIBRATION_ROWS else slice(None)
    calibration = dict(zip(CALIBRATION_KEYS, (p[keep], q[keep], res_p[keep], res_o[keep])))
    bound_meta = {
        "method": "blocked-cv split-conformal", "coverage_target": COVERAGE, "folds": int(folds),
        "block_m": float(block_m), "neighbours": NEIGHBOURS, "samples": int(n),
        "calibration_rows": int(len(calibration["position_m"])),
        "pos_quantile": q_p, "ori_quantile": q_o,
        "pos_outside_slope": float(slopes[0]), "ori_outside_slope": float(slopes[1]),
        "cv_log_dk_p95": seen,
        "outside_ref_m": float(edge),
        "pos_feature_coef": [float(v) for v in beta_p], "ori_feature_coef": [float(v) for v in beta_o],
        "features": ["intercept", "log d_k (m)", "log local noise", "log |p| (m)", "outside the model",
                     "local log residual"],
        "cv": {"pos_coverage": float(cov_p.mean()), "ori_coverage": float(cov_o.mean()),
               "pos_median_residual_m": float(np.median(norm_p)), "ori_median_residual_rad": float(np.median(norm_o)),
               "pos_median_bound_m": float(np.median(cv_q_p * scale_p)),
               "ori_median_bound_rad": float(np.median(cv_q_o * scale_o)),
               "pos_quantile": cv_q_p, "ori_quantile": cv_q_o},
        "learning_curve_factor": {"position": factor[0], "orientation": factor[1],
                                  "folds_refitted": len(d_p)},
        "grid": {"origin_m": origin.tolist(), "resolution_m": float(res), "shape": list(shape)},
    }
    return ErrorBound(bound_meta, log_pos_grid, log_ori_grid, coef_p, coef_o, calibration)
