"""Does a correction model still hold? A test on a few fresh paired readings (``arreg lut check``).

A new metal object (a cart wheeled in, a cabinet moved) changes the tracker's error
*coherently*: every reading in a region is pushed the same way, strongly near the metal and
weakly far from it. So the check tests two things about the fresh readings' remaining
errors ``r_i = truth - corrected`` (m), each normalised by the model's own per-reading bound
scale ``s_i`` (:meth:`ErrorBound.scale`): ``u_i = r_i / s_i``.

1. **Mean normalised residual vector** (a Hotelling statistic):
   ``T = n m^T Σ^-1 m``, ``m = mean(u_i)``. Unchanged, the residuals point every way and
   ``m`` stays near zero; a coherent shift moves it. ``Σ`` and the threshold come from the
   residuals the model did NOT see (:attr:`ErrorBound.calibration`, out-of-fold): the
   ``1 - alpha/3`` quantile of ``T`` over :data:`MC_SESSIONS` Monte-Carlo sessions of the same
   size drawn from them (fixed seed: the same input gives the same verdict).
2. **Exceedances**: how many readings' residual exceeds their 95 % bound. Unchanged, each
   does so with probability 1 - 0.95; the threshold is the smallest count whose binomial
   tail is ``<= alpha/3``.
3. **The largest normalised residual** ``max |u_i|``: metal near one part of the volume moves the
   few readings there far beyond their bound while the mean and the count barely change (the
   cart of ``assets/labs/unc-lab-cart.toml``: 19 mm within 1 m of it, under 1 mm beyond 1.6 m).
   Its threshold is the ``1 - alpha/3`` quantile over the same Monte-Carlo sessions.

Any firing says ``recalibrate`` (Bonferroni: the false-alarm rate is at most ``alpha``).
The calibration residuals come from fold models with holes, so they run a little wider than
a fresh reading's against the full model; they are shrunk so that their 95 % quantile of
``|u|`` is the bound's own conformal quantile (:attr:`ErrorBound.pos_quantile`), which is what
the bound promises for fresh readings. Measured false-alarm and detection rates:
``benchmarks/RESULTS.md`` ("Drift check").
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.stats import binom

MIN_READINGS = 10
ALPHA = 0.05
BOUND_COVERAGE = 0.95  # the bound's promise: what fraction of readings it covers
MC_SESSIONS = 20000
MC_SEED = 0
VALID, RECALIBRATE = "valid", "recalibrate"


@dataclass(frozen=True)
class DriftCheck:
    """The verdict on ``n`` fresh readings (all inside the model, passing the noise cut-offs)
    and why. Positions in the transmitter frame, metres; residuals true - corrected."""

    verdict: str
    n: int
    alpha: float
    mean_statistic: float  # T
    mean_threshold: float
    exceedances: int
    exceedance_threshold: int
    mean_residual_m: np.ndarray  # (3,) the mean residual vector
    position_m: np.ndarray  # (n, 3) the readings' measured positions
    residual_m: np.ndarray  # (n, 3)
    bound_m: np.ndarray  # (n,) each reading's 95 % position bound
    sample_id: np.ndarray  # (n,)
    max_statistic: float = 0.0  # the largest |residual| / bound scale of the session
    max_threshold: float = float("inf")

    @property
    def exceeding(self) -> np.ndarray:
        """Mask (n,) of the readings whose residual exceeds their bound: the region that moved."""
        return np.linalg.norm(self.residual_m, axis=1) > self.bound_m

    @property
    def reasons(self) -> list[str]:
        out = []
        if self.mean_statistic > self.mean_threshold:
            out.append("mean residual vector")
        if self.exceedances >= self.exceedance_threshold:
            out.append("exceedance count")
        if self.max_statistic > self.max_threshold:
            out.append("largest normalised residual")
        return out

    def moved_region(self) -> dict | None:
        """Centroid and box (m) of the exceeding readings, None if none exceeds."""
        mask = self.exceeding
        if not mask.any():
            return None
        p = self.position_m[mask]
        return {"sample_ids": [int(i) for i in self.sample_id[mask]], "centroid_m": p.mean(0).tolist(),
                "box_min_m": p.min(0).tolist(), "box_max_m": p.max(0).tolist()}


def null_residuals(bound) -> np.ndarray:
    """The calibration residuals (M, 3) normalised by the bound's scale and shrunk to its quantile."""
    cal = bound.calibration
    scale, _ = bound.scale(cal["position_m"], cal["quat_wxyz"])
    u = cal["pos_residual_m"] / scale[:, None]
    u = u[np.all(np.isfinite(u), axis=1)]
    return u * (bound.pos_quantile / np.quantile(np.linalg.norm(u, axis=1), BOUND_COVERAGE))


def hotelling(u: np.ndarray, inv_cov: np.ndarray) -> np.ndarray:
    """``n m^T Σ^-1 m`` of normalised residuals (..., n, 3)."""
    m = u.mean(axis=-2)
    return u.shape[-2] * np.einsum("...i,ij,...j->...", m, inv_cov, m)


TESTS = 3  # the mean vector, the exceedance count, the largest residual: each at alpha / TESTS


def thresholds(bound, n: int, alpha: float = ALPHA) -> tuple[np.ndarray, float, int, float]:
    """Σ^-1 (3, 3), the mean statistic's, the exceedance count's and the largest normalised
    residual's thresholds for ``n`` readings."""
    u = null_residuals(bound)
    inv_cov = np.linalg.inv(u.T @ u / len(u))  # second moment about 0: unchanged residuals have mean 0
    rng = np.random.default_rng(MC_SEED)
    draws = u[rng.integers(len(u), size=(MC_SESSIONS, n))]
    t_threshold = float(np.quantile(hotelling(draws, inv_cov), 1.0 - alpha / TESTS))
    # smallest k with P(K >= k) <= alpha/TESTS, K ~ Binomial(n, 1 - coverage)
    k_threshold = int(binom.isf(alpha / TESTS, n, 1.0 - BOUND_COVERAGE)) + 1
    m_threshold = float(np.quantile(np.linalg.norm(draws, axis=2).max(axis=1), 1.0 - alpha / TESTS))
    return inv_cov, t_threshold, k_threshold, m_threshold


def check_drift(model, position_m, quat_wxyz, truth_position_m, sample_id=None, alpha: float = ALPHA) -> DriftCheck:
    """Test measured poses (n, 3), (n, 4) against their truth positions (n, 3) with ``model``
    (which needs a bound). The caller keeps only readings inside the model (see the module docstring)."""
    if model.bound is None:
        raise ValueError(model.NO_BOUND)
    p = np.asarray(position_m, float).reshape(-1, 3)
    q = np.asarray(quat_wxyz, float).reshape(-1, 4)
    n = len(p)
    if n < MIN_READINGS:
        raise ValueError(f"{n} readings; the drift check needs at least {MIN_READINGS}")
    corrected, _, pos95, _ = model.correct_with_bound(p, q)
    residual = np.asarray(truth_position_m, float).reshape(-1, 3) - corrected
    scale, _ = model.bound.scale(p, q)
    inv_cov, t_threshold, k_threshold, m_threshold = thresholds(model.bound, n, alpha)
    u = residual / scale[:, None]
    t = float(hotelling(u, inv_cov))
    k = int(np.sum(np.linalg.norm(residual, axis=1) > pos95))
    m = float(np.linalg.norm(u, axis=1).max())
    verdict = RECALIBRATE if t > t_threshold or k >= k_threshold or m > m_threshold else VALID
    ids = np.arange(n) if sample_id is None else np.asarray(sample_id)
    return DriftCheck(verdict, n, alpha, t, t_threshold, k, k_threshold, residual.mean(0), p, residual, pos95, ids,
                      m, m_threshold)
