"""Resampling scattered calibration samples onto a regular grid (paper §4.2).

At each grid point, the samples within ``cutoff`` of it (by *measured* position) are
averaged with Gaussian weights ``exp(-d² / 2σ²)`` (peak 1, so ``min_weight`` = 0.01
means roughly "one sample within 3σ"): position corrections by the weighted mean,
orientation errors by the weighted SVD average of their matrices (Curtis 1993). A grid
point is *valid* when it has at least ``min_samples`` samples and ``min_weight`` total
weight. Every other grid point is filled by a smooth extension from the valid ones, so
trilinear interpolation of the table is C0 everywhere.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from arreg.calib import rotations as rot
from arreg.calib.averaging import project_to_rotation


@dataclass
class Grid:
    """Regular grid: point (i, j, k) is at ``origin_m + resolution_m * (i, j, k)``."""

    origin_m: np.ndarray  # (3,)
    resolution_m: float
    shape: tuple[int, int, int]

    @classmethod
    def covering(cls, points_m: np.ndarray, resolution_m: float) -> "Grid":
        """Smallest grid on multiples of ``resolution_m`` containing every point."""
        if resolution_m <= 0:
            raise ValueError(f"resolution must be positive, got {resolution_m}")
        lo = np.floor(points_m.min(axis=0) / resolution_m) * resolution_m
        hi = np.ceil(points_m.max(axis=0) / resolution_m) * resolution_m
        shape = np.maximum(np.rint((hi - lo) / resolution_m).astype(int) + 1, 2)
        return cls(lo, float(resolution_m), tuple(int(s) for s in shape))

    def points(self) -> np.ndarray:
        """(nx*ny*nz, 3) grid point positions, C order (x slowest)."""
        axes = [self.origin_m[d] + self.resolution_m * np.arange(self.shape[d]) for d in range(3)]
        return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)


@dataclass
class Resampled:
    """Per grid point (flattened, G rows): corrections, counts, weights, validity."""

    delta_m: np.ndarray  # (G, 3)
    error_quat_wxyz: np.ndarray  # (G, 4)
    count: np.ndarray  # (G,) samples within the cutoff
    weight: np.ndarray  # (G,) total Gaussian weight
    valid: np.ndarray  # (G,) bool


def resample(grid_points_m: np.ndarray, sample_position_m: np.ndarray, delta_m: np.ndarray,
             error_quat_wxyz: np.ndarray, sigma_m: float, cutoff_m: float, min_samples: int,
             min_weight: float) -> Resampled:
    """Gaussian-weighted averages at each grid point (vectorised with KD-trees)."""
    pairs = cKDTree(grid_points_m).sparse_distance_matrix(cKDTree(sample_position_m), cutoff_m,
                                                           output_type="ndarray")
    g, s, d = pairs["i"], pairs["j"], pairs["v"]
    n = len(grid_points_m)
    w = np.exp(-0.5 * (d / sigma_m) ** 2)
    count = np.bincount(g, minlength=n)
    weight = np.bincount(g, w, minlength=n)
    valid = (count >= min_samples) & (weight >= min_weight) & (weight > 0)
    safe = np.where(weight > 0, weight, 1.0)
    delta = np.stack([np.bincount(g, w * delta_m[s, c], minlength=n) for c in range(3)], axis=1) / safe[:, None]
    mats = rot.matrix_from_quat(error_quat_wxyz)[s].reshape(-1, 9)
    summed = np.stack([np.bincount(g, w * mats[:, c], minlength=n) for c in range(9)], axis=1)
    quat = np.tile(rot.IDENTITY_WXYZ, (n, 1))
    if valid.any():
        quat[valid] = rot.quat_from_matrix(project_to_rotation(summed[valid].reshape(-1, 3, 3)))
    delta[~valid] = 0.0
    return Resampled(delta, quat, count, weight, valid)


def resample_loop(grid_points_m, sample_position_m, delta_m, error_quat_wxyz, sigma_m, cutoff_m,
                  min_samples, min_weight) -> Resampled:
    """The straightforward per-grid-point loop :func:`resample` replaces (benchmark baseline)."""
    n = len(grid_points_m)
    out = Resampled(np.zeros((n, 3)), np.tile(rot.IDENTITY_WXYZ, (n, 1)), np.zeros(n, int), np.zeros(n),
                    np.zeros(n, bool))
    mats = rot.matrix_from_quat(error_quat_wxyz)
    for i, gp in enumerate(grid_points_m):
        d = np.linalg.norm(sample_position_m - gp, axis=1)
        near = d <= cutoff_m
        w = np.exp(-0.5 * (d[near] / sigma_m) ** 2)
        out.count[i], out.weight[i] = near.sum(), w.sum()
        if out.count[i] >= min_samples and out.weight[i] >= min_weight and out.weight[i] > 0:
            out.valid[i] = True
            out.delta_m[i] = (w[:, None] * delta_m[near]).sum(axis=0) / w.sum()
            m = project_to_rotation((w[:, None, None] * mats[near]).sum(axis=0))
            out.error_quat_wxyz[i] = rot.quat_from_matrix(m)
    return out


def fill_invalid(values: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Extend ``values`` (nx, ny, nz, C) from ``valid`` (nx, ny, nz) points to all points.

    Onion peeling: each pass gives every unknown point next to known ones the mean of
    its known 3×3×3 neighbours, so values spread outwards smoothly, without the jumps a
    nearest-valid fill has at Voronoi borders.
    """
    if not valid.any():
        raise ValueError("no valid grid point: too few samples for these cutoff/min-samples/min-weight settings")
    known = valid.astype(float)
    out = np.where(valid[..., None], values, 0.0)
    while known.min() == 0:
        weight = ndimage.uniform_filter(known, size=3, mode="constant")
        sums = np.stack([ndimage.uniform_filter(out[..., c] * known, size=3, mode="constant")
                         for c in range(values.shape[-1])], axis=-1)
        # uniform_filter keeps running sums, so "no known neighbour" comes out as ~1e-17,
        # not 0; a real neighbour contributes at least 1/27.
        frontier = (known == 0) & (weight > 0.5 / 27)
        out[frontier] = sums[frontier] / weight[frontier, None]
        known[frontier] = 1.0
    return out


def fill_table(delta_m: np.ndarray, error_quat_wxyz: np.ndarray, valid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fill invalid grid points of (nx, ny, nz, 3) deltas and (nx, ny, nz, 4) error quaternions.

    Rotations are extended as rotation vectors, which is exact enough for the few-degree
    errors a tracker has (the extension is far from the data anyway).
    """
    stacked = np.concatenate([delta_m, rot.rotvec_from_quat(error_quat_wxyz)], axis=-1)
    filled = fill_invalid(stacked, valid)
    quat = np.where(valid[..., None], error_quat_wxyz, rot.quat_from_rotvec(filled[..., 3:]))
    return filled[..., :3], rot.canonical(quat)
