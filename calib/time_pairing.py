"""Pairing two pose streams in time: truth interpolated to each tracker reading's instant.

Two trackers streamed side by side (an EM sensor and an optical marker on one rigid body) never
sample at the same instants. Each EM reading at ``t`` is paired with the truth *at* ``t``:
position interpolated linearly, rotation by slerp (:func:`arreg.calib.rotations.quat_slerp`),
between the two truth readings that bracket ``t``. Interpolating across a long gap would invent a
pose, so a pair whose nearest truth reading is more than ``max_skew_s`` away is rejected and
counted; so is a reading outside the truth's time span (no extrapolation).

Both time arrays must be on one clock: remove a clock offset first
(:mod:`arreg.calib.clock_offset`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from arreg.calib import rotations as rot

DEFAULT_MAX_SKEW_S = 0.005


def interpolate_poses(t_s: ArrayLike, position_m: ArrayLike, quat_wxyz: ArrayLike, t_new_s: ArrayLike
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Poses of a stream (N,), (N, 3), (N, 4) at times ``t_new_s`` (K,): linear / slerp between
    the bracketing readings, clamped to the first and last reading outside the span.

    ``t_s`` must be increasing (N >= 1).
    """
    t = np.asarray(t_s, float)
    p = np.asarray(position_m, float)
    q = np.asarray(quat_wxyz, float)
    tn = np.asarray(t_new_s, float)
    if len(t) == 0:
        raise ValueError("cannot interpolate an empty stream")
    if len(t) == 1:
        return np.repeat(p, len(tn), axis=0), np.repeat(q, len(tn), axis=0)
    hi = np.clip(np.searchsorted(t, tn, side="right"), 1, len(t) - 1)
    lo = hi - 1
    span = t[hi] - t[lo]
    f = np.clip((tn - t[lo]) / np.where(span > 0, span, 1.0), 0.0, 1.0)
    pos = p[lo] + f[:, None] * (p[hi] - p[lo])
    return pos, rot.quat_slerp(q[lo], q[hi], f)


@dataclass(frozen=True)
class Pairs:
    """EM readings paired with the truth at their instants.

    index : (K,) indices of the paired readings in the EM stream, ascending.
    position_m, quat_wxyz : (K, 3), (K, 4) the truth interpolated to those readings' times.
    skew_s : (K,) distance to the nearest truth reading of each pair.
    rejected_skew : readings whose nearest truth reading was more than ``max_skew_s`` away.
    rejected_outside : readings before the first or after the last truth reading.
    """

    index: np.ndarray
    position_m: np.ndarray
    quat_wxyz: np.ndarray
    skew_s: np.ndarray
    rejected_skew: int
    rejected_outside: int

    def __len__(self) -> int:
        return len(self.index)


def pair_by_time(t_em_s: ArrayLike, t_truth_s: ArrayLike, truth_position_m: ArrayLike, truth_quat_wxyz: ArrayLike,
                 max_skew_s: float = DEFAULT_MAX_SKEW_S) -> Pairs:
    """Pair each EM reading at ``t_em_s`` (N,) with the truth stream interpolated to it.

    Parameters
    ----------
    t_em_s : (N,) EM reading times, seconds (any order).
    t_truth_s : (M,) increasing truth reading times on the same clock.
    truth_position_m, truth_quat_wxyz : (M, 3), (M, 4) truth poses (e.g. ``marker2tracker``).
    max_skew_s : the largest distance to the nearest truth reading a pair may have (default 5 ms).
    """
    te = np.asarray(t_em_s, float).reshape(-1)
    tt = np.asarray(t_truth_s, float).reshape(-1)
    if max_skew_s < 0:
        raise ValueError(f"max_skew_s must be >= 0, got {max_skew_s}")
    if len(tt) and np.any(np.diff(tt) < 0):
        raise ValueError("truth times must be increasing")
    if len(tt) == 0:
        empty = np.zeros(0, dtype=np.int64)
        return Pairs(empty, np.zeros((0, 3)), np.zeros((0, 4)), np.zeros(0), 0, len(te))
    inside = (te >= tt[0]) & (te <= tt[-1])
    hi = np.clip(np.searchsorted(tt, te, side="left"), 0, len(tt) - 1)
    lo = np.clip(hi - 1, 0, len(tt) - 1)
    skew = np.minimum(np.abs(te - tt[lo]), np.abs(tt[hi] - te))
    close = skew <= max_skew_s
    keep = np.flatnonzero(inside & close)
    pos, quat = interpolate_poses(tt, truth_position_m, truth_quat_wxyz, te[keep])
    return Pairs(keep, pos, quat, skew[keep], int(np.sum(inside & ~close)), int(np.sum(~inside)))
