"""Averaging readings: positions by the mean, rotations by SVD (Curtis et al. 1993).

The paper's §3.4: sum the rotation matrices, take the SVD of the sum and project to
the nearest rotation. For a weighted average the matrices are weighted. This is the
chordal L2 mean, the same quantity scipy's ``Rotation.mean`` computes from
quaternions; the tests check the two agree.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from arreg.calib import rotations as rot


def project_to_rotation(matrix: ArrayLike) -> np.ndarray:
    """Nearest rotation matrix (Frobenius) to each (..., 3, 3) matrix, det = +1."""
    m = np.asarray(matrix, dtype=float)
    u, _, vt = np.linalg.svd(m)
    d = np.sign(np.linalg.det(u @ vt))
    d = np.where(d == 0, 1.0, d)
    fix = np.ones(m.shape[:-2] + (3,))
    fix[..., 2] = d
    return (u * fix[..., None, :]) @ vt


def average_rotation_matrices(matrices: ArrayLike, weights: ArrayLike | None = None, axis: int = -3) -> np.ndarray:
    """SVD average of rotation matrices along ``axis`` (default: the stack axis)."""
    m = np.asarray(matrices, dtype=float)
    axis = axis % m.ndim
    if weights is None:
        summed = m.sum(axis=axis)
    else:
        w = np.asarray(weights, dtype=float)
        w = np.expand_dims(w, (-1, -2))
        summed = (m * w).sum(axis=axis)
    return project_to_rotation(summed)


def average_quaternions(quats_wxyz: ArrayLike, weights: ArrayLike | None = None) -> np.ndarray:
    """SVD average of quaternions (..., N, 4) over the N axis -> (..., 4)."""
    q = np.asarray(quats_wxyz, dtype=float)
    if q.shape[-2] == 0:
        raise ValueError("cannot average zero rotations")
    return rot.quat_from_matrix(average_rotation_matrices(rot.matrix_from_quat(q), weights))


def average_quaternions_scipy(quats_wxyz: ArrayLike, weights: ArrayLike | None = None) -> np.ndarray:
    """Cross-check: scipy's ``Rotation.mean`` of (N, 4) quaternions."""
    return rot.quat_from_rotation(rot.rotation_from_quat(quats_wxyz).mean(weights=weights))


def average_positions(positions_m: ArrayLike, weights: ArrayLike | None = None) -> np.ndarray:
    """(Weighted) mean of (..., N, 3) positions over N."""
    p = np.asarray(positions_m, dtype=float)
    if weights is None:
        return p.mean(axis=-2)
    w = np.asarray(weights, dtype=float)
    return (p * w[..., None]).sum(axis=-2) / w.sum(axis=-1)[..., None]
