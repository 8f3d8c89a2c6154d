"""The offset between two pose streams' clocks, from the motion they both saw.

Two trackers on one rigid body (an EM sensor and an optical marker) stamp their readings on
their own clocks. The fixed transforms between the bodies' frames (``marker2receiver``) and
between the trackers' frames (``tracker2transmitter``) are unknown at this point, so the streams
are compared through quantities those transforms do not change:

* the **angular speed** ``|omega|``, the same for every frame rigidly attached to the body and
  whatever the tracker's frame (exactly invariant): the signal used;
* the **linear speed** of each tracked origin, invariant to the trackers' frames but not to the
  lever arm between the two origins (``v_b = v_a + omega x r``), which skews its peak: on the
  simulated freehand session with a 90 mm lever arm it was off by up to 3.3 ms where the
  angular speed was within 0.02 ms. It is the fallback for a body that only translates.

Each stream is resampled on one uniform time base (``step_s``; linear position, slerp
rotation), its speeds taken over a ``baseline_s`` baseline (dividing the readings' noise),
z-normalised, and the two cross-correlated over lags up to ``max_offset_s``; the peak is refined
below the step by a parabola through its neighbours. The same idea as the pipeline's tracker
latency (:mod:`arreg.app.pipeline.latency`), here for two pose streams.

Convention: ``offset_s`` is how much later stream B stamps a physical instant than stream A,
``t_B = t_A + offset_s``; map B onto A's clock with ``t_B - offset_s``.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import ArrayLike

from arreg.calib import rotations as rot
from arreg.calib.time_pairing import interpolate_poses

MIN_OVERLAP_S = 2.0


@dataclass(frozen=True)
class ClockOffset:
    """``offset_s`` (B minus A, seconds; NaN when it could not be estimated), the peak's
    normalised ``correlation`` (-1..1), and the ``overlap_s`` of the streams that was compared."""

    offset_s: float
    correlation: float
    overlap_s: float

    @property
    def ok(self) -> bool:
        return bool(np.isfinite(self.offset_s))

    def to_json(self) -> dict:
        return {k: (None if not np.isfinite(v) else float(v)) for k, v in asdict(self).items()}


def speeds(t_s: ArrayLike, position_m: ArrayLike, quat_wxyz: ArrayLike, grid_s: np.ndarray, baseline_s: float
           ) -> tuple[np.ndarray, np.ndarray]:
    """Linear (m/s) and angular (rad/s) speed of a stream at ``grid_s``, each over ``baseline_s``
    centred on the grid time (the stream interpolated at both ends)."""
    half = 0.5 * baseline_s
    p0, q0 = interpolate_poses(t_s, position_m, quat_wxyz, grid_s - half)
    p1, q1 = interpolate_poses(t_s, position_m, quat_wxyz, grid_s + half)
    return np.linalg.norm(p1 - p0, axis=1) / baseline_s, rot.angle_between_rad(q0, q1) / baseline_s


def _normalised(x: np.ndarray) -> np.ndarray | None:
    s = np.std(x)
    return None if s < 1e-9 else (x - np.mean(x)) / s


def estimate_clock_offset(t_a_s: ArrayLike, position_a_m: ArrayLike, quat_a_wxyz: ArrayLike,
                          t_b_s: ArrayLike, position_b_m: ArrayLike, quat_b_wxyz: ArrayLike,
                          max_offset_s: float = 0.25, step_s: float = 0.002, baseline_s: float = 0.05,
                          min_speed_m_s: float = 0.02) -> ClockOffset:
    """Estimate ``t_B - t_A`` for one physical instant from the two streams' motion.

    Parameters
    ----------
    t_a_s, position_a_m, quat_a_wxyz : stream A, (N,), (N, 3), (N, 4); increasing times.
    t_b_s, position_b_m, quat_b_wxyz : stream B, (M,), (M, 3), (M, 4); increasing times.
    max_offset_s : the largest offset searched, either sign.
    step_s : the common time base's step (the peak is refined below it).
    baseline_s : the speeds' baseline; longer divides more noise, shorter keeps more detail.
    min_speed_m_s : stream A must move at least this fast (its linear-speed spread) somewhere, or
        turn (angular-speed spread 1e-3 rad/s), else the result is NaN: a still body has no clock
        to read.

    Returns NaN when the streams overlap less than :data:`MIN_OVERLAP_S` beyond the search range
    or do not move.
    """
    ta, tb = np.asarray(t_a_s, float), np.asarray(t_b_s, float)
    if len(ta) < 2 or len(tb) < 2:
        return ClockOffset(float("nan"), float("nan"), 0.0)
    # Relative to A's first reading: np.arange from ~1.7e9 s (Unix stamps) rounds its step to
    # 2.4e-7 s, a drift of milliseconds over a minute-long time base.
    ta, tb = ta - ta[0], tb - ta[0]
    n_lag = int(round(max_offset_s / step_s))
    reach = n_lag * step_s
    start = max(ta[0], tb[0] + reach) + baseline_s
    end = min(ta[-1], tb[-1] - reach) - baseline_s
    overlap = end - start
    if overlap < MIN_OVERLAP_S:
        return ClockOffset(float("nan"), float("nan"), max(overlap, 0.0))
    grid_a = np.arange(start, end, step_s)
    grid_b = grid_a[0] + step_s * np.arange(-n_lag, len(grid_a) + n_lag)
    v_a, w_a = speeds(ta, position_a_m, quat_a_wxyz, grid_a, baseline_s)
    v_b, w_b = speeds(tb, position_b_m, quat_b_wxyz, grid_b, baseline_s)
    if np.std(v_a) < min_speed_m_s and np.std(w_a) < 1e-3:
        return ClockOffset(float("nan"), float("nan"), float(overlap))
    turning = _normalised(w_a) if np.std(w_a) >= 1e-3 else None
    pairs = [(turning, w_b)] if turning is not None else [(_normalised(v_a), v_b)]
    n = len(grid_a)
    scores = np.zeros(2 * n_lag + 1)
    for a, b in pairs:
        # lag k compares A with B's window b[k:k+n]; A has zero mean, so the normalised
        # correlation is the dot product over the window's own standard deviation
        dots = np.correlate(b, a, mode="valid") / n
        c1 = np.concatenate([[0.0], np.cumsum(b)])
        c2 = np.concatenate([[0.0], np.cumsum(b * b)])
        mean = (c1[n:] - c1[:-n]) / n
        std = np.sqrt(np.maximum((c2[n:] - c2[:-n]) / n - mean ** 2, 0.0))
        scores += np.where(std > 1e-12, dots / np.where(std > 1e-12, std, 1.0), 0.0)
    scores /= len(pairs)
    k = int(np.argmax(scores))
    lag = (k - n_lag) * step_s
    if 0 < k < len(scores) - 1:
        s0, s1, s2 = scores[k - 1:k + 2]
        denom = s0 - 2 * s1 + s2
        if denom < 0:
            lag += 0.5 * step_s * (s0 - s2) / denom
    return ClockOffset(float(lag), float(scores[k]), float(overlap))
