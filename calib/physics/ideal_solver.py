"""The tracker's own pose solver: it assumes an ideal dipole field and a perfect receiver.

Given the measured 3×3 matrix ``M ≈ R^T T(p)`` (receiver coil i × transmitter dipole j) it
recovers position ``p`` and rotation ``R`` (receiver2transmitter), like SPASYN (Kuipers 1980):

1. closed form: ``S = M^T M = T(p)^2 = (I + 3 p̂ p̂^T) / r^6`` whatever ``R`` is, so
   ``trace S = 6 / r^6`` gives the range and the eigenvector of the largest eigenvalue the
   direction, up to sign. The sign is the hemisphere ambiguity (a dipole field is even,
   ``T(-p) = T(p)``): the device keeps the configured hemisphere. Then
   ``R^T = M T(p)^-1``, projected onto SO(3) by SVD.
2. refinement: batched Gauss-Newton (Levenberg damped) on the 9 residuals ``M - R^T T(p)``
   over 6 DOF, so the answer is the ideal-model least-squares fit.

Where the real field is distorted or the receiver imperfect, the answer is wrong in exactly
the way a real device's is.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from arreg.calib import rotations as rot
from arreg.calib.physics.dipole import dipole_tensor, dipole_tensor_derivative

# The FOB's HEMISPHERE command names (fob-protocol.md), as the axis the position must lie along.
HEMISPHERES = {
    "forward": (1.0, 0.0, 0.0), "aft": (-1.0, 0.0, 0.0),
    "right": (0.0, 1.0, 0.0), "left": (0.0, -1.0, 0.0),
    "lower": (0.0, 0.0, 1.0), "upper": (0.0, 0.0, -1.0),
}

_DAMPING = 1e-9  # relative Levenberg damping: only guards against singular normal equations


def _skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrices (..., 3, 3) of vectors (..., 3)."""
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2], out[..., 1, 2] = -v[..., 2], v[..., 1], -v[..., 0]
    out[..., 1, 0], out[..., 2, 0], out[..., 2, 1] = v[..., 2], -v[..., 1], v[..., 0]
    return out


_BASIS = _skew(np.eye(3))  # (3, 3, 3): [e_k]x


def project_rotation(m: np.ndarray) -> np.ndarray:
    """Nearest rotation matrices (..., 3, 3) in the Frobenius sense (SVD, det +1)."""
    u, _, vt = np.linalg.svd(m)
    d = np.sign(np.linalg.det(u @ vt))
    u[..., :, 2] *= d[..., None]
    return u @ vt


def closed_form(measured: ArrayLike, hemisphere: str = "lower") -> tuple[np.ndarray, np.ndarray]:
    """Position (N, 3) m and rotation matrices (N, 3, 3) from measurements (N, 3, 3)."""
    m = np.asarray(measured, dtype=float).reshape(-1, 3, 3)
    s = np.swapaxes(m, -1, -2) @ m
    r = (6.0 / np.trace(s, axis1=-2, axis2=-1)) ** (1.0 / 6.0)
    _, vecs = np.linalg.eigh(s)
    direction = vecs[..., :, 2]
    h = np.asarray(HEMISPHERES[hemisphere])
    direction = np.where((direction @ h)[:, None] < 0, -direction, direction)
    position = r[:, None] * direction
    # T(p)^-1 = r^3 (3/2 p̂p̂^T - I): eigenvalues 2 and -1 of 3p̂p̂^T - I inverted.
    t_inv = r[:, None, None] ** 3 * (1.5 * direction[:, :, None] * direction[:, None, :] - np.eye(3))
    rotation = project_rotation(np.swapaxes(m @ t_inv, -1, -2))
    return position, rotation


def ideal_jacobian(position_m: np.ndarray, rotation: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The ideal model ``R^T T(p)`` (N, 3, 3) at poses (N, 3), (N, 3, 3) and its Jacobian (N, 9, 6):
    rows the model's elements in row-major order, columns ``d/dp`` (3, per metre) then ``d/dδ``
    (3, per radian) for the receiver-frame perturbation ``R <- R exp([δ]x)``."""
    r_t = np.swapaxes(rotation, -1, -2)
    model = r_t @ dipole_tensor(position_m)
    jac = np.empty((len(position_m), 9, 6))
    dt = dipole_tensor_derivative(position_m)  # (N, 3, 3, 3), last axis = d/dp_k
    jac[:, :, :3] = (r_t @ dt.reshape(-1, 3, 9)).reshape(-1, 9, 3)
    jac[:, :, 3:] = -np.moveaxis((_BASIS[None] @ model[:, None]).reshape(-1, 3, 9), 1, 2)
    return model, jac


def refine(measured: ArrayLike, position_m: np.ndarray, rotation: np.ndarray,
           iterations: int = 8, tolerance_m: float = 1e-10) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Newton refinement of (position (N, 3), rotation (N, 3, 3)) against the ideal model.

    The rotation is perturbed on the right, ``R <- R exp([δ]x)`` (receiver frame), so the model
    ``R^T T(p)`` changes by ``-[δ]x R^T T(p)``. Stops early once every step is below ``tolerance_m``.
    """
    m = np.asarray(measured, dtype=float).reshape(-1, 3, 3)
    p, rmat = position_m.copy(), rotation.copy()
    for _ in range(iterations):
        model, jac = ideal_jacobian(p, rmat)
        resid = (m - model).reshape(-1, 9)
        jt = np.swapaxes(jac, 1, 2)
        normal = jt @ jac
        normal += _DAMPING * np.trace(normal, axis1=1, axis2=2)[:, None, None] * np.eye(6)
        step = np.linalg.solve(normal, (jt @ resid[:, :, None]))[..., 0]
        # Trust region: a step of at most a quarter of the range and 0.3 rad keeps Gauss-Newton
        # from overshooting when started far off (the closed form normally starts it very close).
        shrink = np.minimum(1.0, np.minimum(0.25 * np.linalg.norm(p, axis=1) / (np.linalg.norm(step[:, :3], axis=1) + 1e-300),
                                            0.3 / (np.linalg.norm(step[:, 3:], axis=1) + 1e-300)))
        step = step * shrink[:, None]
        p = p + step[:, :3]
        rmat = rmat @ rot.matrix_from_quat(rot.quat_from_rotvec(step[:, 3:]))
        if np.max(np.abs(step[:, :3])) < tolerance_m:
            break
    return p, rmat


def solve_pose(measured: ArrayLike, hemisphere: str = "lower", iterations: int = 8) -> tuple[np.ndarray, np.ndarray]:
    """Reported receiver2transmitter (position (N, 3) m, quaternion (N, 4) wxyz) for measurements (N, 3, 3)."""
    if np.size(measured) == 0:
        return np.zeros((0, 3)), np.zeros((0, 4))
    p0, r0 = closed_form(measured, hemisphere)
    p, rmat = refine(measured, p0, r0, iterations)
    return p, rot.quat_from_matrix(rmat)
