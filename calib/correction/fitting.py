"""Shared pieces of the global (function-fitting) baselines: polynomial and RBF.

Both fit the position delta and the orientation error's rotation vector (six outputs)
as functions of the measured position, clamp queries to the training data's box (so
the correction extends continuously outside instead of blowing up), and call a point
"inside" when a training sample lies within ``inside_radius`` of it. A position with a NaN
coordinate gets a NaN correction (the clamp and the fit propagate it) and is not inside.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from arreg.calib import rotations as rot
from arreg.calib.correction.base import TrainingData


def targets(data: TrainingData) -> np.ndarray:
    """(S, 6): position delta (m) and error rotation vector (rad)."""
    return np.concatenate([data.position_delta_m, rot.rotvec_from_quat(data.error_quat_wxyz)], axis=1)


def split_outputs(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N, 6) -> position deltas (N, 3), error quaternions (N, 4)."""
    return values[:, :3], rot.quat_from_rotvec(values[:, 3:])


def holdout_split(n: int, fraction: float = 0.2, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Deterministic train/validation index split."""
    order = np.random.default_rng(seed).permutation(n)
    k = max(1, int(round(fraction * n)))
    return order[k:], order[:k]


class SupportRegion:
    """Box clamp and nearest-sample test around the training positions (S, 3)."""

    def __init__(self, positions_m: np.ndarray, inside_radius_m: float):
        self.positions_m = np.asarray(positions_m, float)
        self.lo, self.hi = self.positions_m.min(axis=0), self.positions_m.max(axis=0)
        self.radius = float(inside_radius_m)
        self._tree = cKDTree(self.positions_m)

    def clamp(self, p: np.ndarray) -> np.ndarray:
        return np.clip(p, self.lo, self.hi)

    def inside(self, p: np.ndarray) -> np.ndarray:
        """(N,) bool; a position with a NaN coordinate is not inside (its correction is NaN)."""
        p = np.asarray(p, float).reshape(-1, 3)
        out = np.all(np.isfinite(p), axis=1)
        d, _ = self._tree.query(p[out], k=1, distance_upper_bound=self.radius)
        out[out] = np.isfinite(d)
        return out
