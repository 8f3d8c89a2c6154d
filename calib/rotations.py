"""Rotations as unit quaternions, scalar first ``(w, x, y, z)``.

This is the only module that talks to :class:`scipy.spatial.transform.Rotation`
(scalar last). Everything else in arreg passes ``(..., 4)`` arrays in
``(w, x, y, z)`` order, the order the Flock of Birds and the interchange CSV use.

A quaternion ``q_a2b`` rotates vectors expressed in frame *a* into frame *b*:
``v_b = rotate(q_a2b, v_a)``. Composition follows matrix order:
``q_a2c = quat_multiply(q_b2c, q_a2b)``.

All functions are batched over leading axes.
"""
from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial.transform import Rotation

IDENTITY_WXYZ = np.array([1.0, 0.0, 0.0, 0.0])


def _as_quat(q: ArrayLike) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    if q.shape[-1] != 4:
        raise ValueError(f"quaternion needs 4 components (w, x, y, z), got shape {q.shape}")
    return q


# --- the single scipy boundary ------------------------------------------------------------

def rotation_from_quat(q_wxyz: ArrayLike) -> Rotation:
    """scipy ``Rotation`` from scalar-first quaternions, shape (4,) or (N, 4)."""
    q = _as_quat(q_wxyz)
    return Rotation.from_quat(np.roll(q, -1, axis=-1))


def quat_from_rotation(rotation: Rotation) -> np.ndarray:
    """Scalar-first quaternion(s) with ``w >= 0`` from a scipy ``Rotation``."""
    return canonical(np.roll(rotation.as_quat(), 1, axis=-1))


# --- conversions ----------------------------------------------------------------------------

def matrix_from_quat(q_wxyz: ArrayLike) -> np.ndarray:
    """Rotation matrices, shape (..., 3, 3), from unit quaternions (..., 4)."""
    q = normalize(_as_quat(q_wxyz))
    w, x, y, z = np.moveaxis(q, -1, 0)
    m = np.empty(q.shape[:-1] + (3, 3))
    m[..., 0, 0] = 1 - 2 * (y * y + z * z)
    m[..., 0, 1] = 2 * (x * y - w * z)
    m[..., 0, 2] = 2 * (x * z + w * y)
    m[..., 1, 0] = 2 * (x * y + w * z)
    m[..., 1, 1] = 1 - 2 * (x * x + z * z)
    m[..., 1, 2] = 2 * (y * z - w * x)
    m[..., 2, 0] = 2 * (x * z - w * y)
    m[..., 2, 1] = 2 * (y * z + w * x)
    m[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return m


def quat_from_matrix(matrix: ArrayLike) -> np.ndarray:
    """Unit quaternions (..., 4), ``w >= 0``, from rotation matrices (..., 3, 3).

    Markley's method (J. Guidance 31(2), 2008; the one scipy's ``Rotation.from_matrix`` uses
    for orthonormal input): per matrix, the quaternion component of largest magnitude (chosen
    from the trace and the diagonal) is computed first and the others from it, so none comes
    from a difference of nearly equal numbers. Written here, like :func:`matrix_from_quat`,
    because scipy 1.17 costs ~0.1 ms per call whatever the batch, which a live stream
    converting one OpenIGTLink message at a time cannot afford; one or two matrices take a
    scalar path with the same arithmetic (the same bits as the batched one).
    """
    m = np.asarray(matrix, dtype=float)
    flat = m.reshape(-1, 3, 3)
    if len(flat) <= _SCALAR_BATCH:
        q = np.array([_markley_wxyz(r.tolist()) for r in flat]).reshape(-1, 4)
    else:
        q = _markley_batch(flat)
    return q.reshape(m.shape[:-2] + (4,))


_SCALAR_BATCH = 2


def _markley_wxyz(r: list[list[float]]) -> list[float]:
    """One matrix (nested lists) -> (w, x, y, z), w >= 0: :func:`_markley_batch` in scalars."""
    d = (r[0][0], r[1][1], r[2][2])
    trace = d[0] + d[1] + d[2]
    q = [0.0, 0.0, 0.0, 0.0]  # x, y, z, w while building
    i = max(range(4), key=lambda n: (d[n] if n < 3 else trace, -n))  # first maximum, as argmax
    if i < 3:
        j, k = (i + 1) % 3, (i + 2) % 3
        q[i] = 1 - trace + 2 * r[i][i]
        q[j] = r[j][i] + r[i][j]
        q[k] = r[k][i] + r[i][k]
        q[3] = r[k][j] - r[j][k]
    else:
        q = [r[2][1] - r[1][2], r[0][2] - r[2][0], r[1][0] - r[0][1], 1 + trace]
    norm = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    sign = -1.0 if q[3] < 0 else 1.0
    return [sign * q[3] / norm, sign * q[0] / norm, sign * q[1] / norm, sign * q[2] / norm]


def _markley_batch(flat: np.ndarray) -> np.ndarray:
    d = np.stack([flat[:, 0, 0], flat[:, 1, 1], flat[:, 2, 2]], axis=1)
    trace = d[:, 0] + d[:, 1] + d[:, 2]
    choice = np.argmax(np.column_stack([d, trace]), axis=1)
    q = np.empty((len(flat), 4))  # x, y, z, w while building, as in Markley's paper
    rows = np.arange(len(flat))
    diag = choice < 3
    i, r = choice[diag], rows[diag]
    j, k = (i + 1) % 3, (i + 2) % 3
    q[r, i] = 1 - trace[diag] + 2 * flat[r, i, i]
    q[r, j] = flat[r, j, i] + flat[r, i, j]
    q[r, k] = flat[r, k, i] + flat[r, i, k]
    q[r, 3] = flat[r, k, j] - flat[r, j, k]
    r = rows[~diag]
    q[r, 0] = flat[r, 2, 1] - flat[r, 1, 2]
    q[r, 1] = flat[r, 0, 2] - flat[r, 2, 0]
    q[r, 2] = flat[r, 1, 0] - flat[r, 0, 1]
    q[r, 3] = 1 + trace[~diag]
    q /= np.sqrt(q[:, 0] * q[:, 0] + q[:, 1] * q[:, 1] + q[:, 2] * q[:, 2] + q[:, 3] * q[:, 3])[:, None]
    q *= np.where(q[:, 3] < 0, -1.0, 1.0)[:, None]
    return q[:, [3, 0, 1, 2]]


def quat_from_rotvec(rotvec: ArrayLike) -> np.ndarray:
    """Quaternions from rotation vectors (axis × angle in radians), shape (..., 3)."""
    r = np.asarray(rotvec, dtype=float)
    angle = np.linalg.norm(r, axis=-1, keepdims=True)
    half = 0.5 * angle
    # sin(half)/angle -> 1/2 as angle -> 0
    scale = np.where(angle > 1e-12, np.sin(half) / np.where(angle > 1e-12, angle, 1.0), 0.5)
    return np.concatenate([np.cos(half), r * scale], axis=-1)


def rotvec_from_quat(q_wxyz: ArrayLike) -> np.ndarray:
    """Rotation vectors (..., 3) of the shortest rotation each quaternion represents."""
    q = canonical(normalize(_as_quat(q_wxyz)))
    v = q[..., 1:]
    s = np.linalg.norm(v, axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(s, q[..., :1])
    scale = np.where(s > 1e-12, angle / np.where(s > 1e-12, s, 1.0), 2.0)
    return v * scale


def quat_from_euler_zyx(azimuth: ArrayLike, elevation: ArrayLike, roll: ArrayLike) -> np.ndarray:
    """Quaternion of ``Rz(azimuth) @ Ry(elevation) @ Rx(roll)`` (radians).

    This is the Flock of Birds' ANGLES convention (and the Faro arm's Euler output
    as simulated here): the receiver frame is reached from the transmitter frame by
    rotating about Z, then the new Y, then the new X.
    """
    az, el, ro = (np.asarray(a, dtype=float) for a in (azimuth, elevation, roll))
    hz, hy, hx = 0.5 * az, 0.5 * el, 0.5 * ro
    qz = np.stack([np.cos(hz), 0 * hz, 0 * hz, np.sin(hz)], axis=-1)
    qy = np.stack([np.cos(hy), 0 * hy, np.sin(hy), 0 * hy], axis=-1)
    qx = np.stack([np.cos(hx), np.sin(hx), 0 * hx, 0 * hx], axis=-1)
    return quat_multiply(quat_multiply(qz, qy), qx)


def euler_zyx_from_quat(q_wxyz: ArrayLike) -> np.ndarray:
    """``(azimuth, elevation, roll)`` in radians, shape (..., 3); inverse of
    :func:`quat_from_euler_zyx` (elevation in [-pi/2, pi/2])."""
    m = matrix_from_quat(q_wxyz)
    elevation = np.arcsin(np.clip(-m[..., 2, 0], -1.0, 1.0))
    azimuth = np.arctan2(m[..., 1, 0], m[..., 0, 0])
    roll = np.arctan2(m[..., 2, 1], m[..., 2, 2])
    return np.stack([azimuth, elevation, roll], axis=-1)


# --- algebra --------------------------------------------------------------------------------

def normalize(q_wxyz: ArrayLike) -> np.ndarray:
    q = _as_quat(q_wxyz)
    # what np.linalg.norm(q, axis=-1) computes, without its per-call checks (a reading at a time)
    n = np.sqrt(np.add.reduce(q * q, axis=-1, keepdims=True))
    if (n == 0).any():
        raise ValueError("zero-length quaternion")
    return q / n


def canonical(q_wxyz: ArrayLike) -> np.ndarray:
    """The same rotations with ``w >= 0`` (q and -q are one rotation)."""
    q = _as_quat(q_wxyz)
    return np.where(q[..., :1] < 0, -q, q)


def quat_conjugate(q_wxyz: ArrayLike) -> np.ndarray:
    """Conjugate = inverse for unit quaternions: ``q_b2a`` from ``q_a2b``."""
    q = _as_quat(q_wxyz)
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def quat_multiply(q1: ArrayLike, q2: ArrayLike) -> np.ndarray:
    """Hamilton product ``q1 * q2`` (apply q2 first, then q1)."""
    a, b = _as_quat(q1), _as_quat(q2)
    w1, x1, y1, z1 = np.moveaxis(a, -1, 0)
    w2, x2, y2, z2 = np.moveaxis(b, -1, 0)
    return np.stack([
        w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
        w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
        w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
        w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
    ], axis=-1)


def rotate(q_a2b: ArrayLike, v_a: ArrayLike) -> np.ndarray:
    """Rotate vectors (..., 3) expressed in frame a into frame b."""
    m = matrix_from_quat(q_a2b)
    return np.einsum("...ij,...j->...i", m, np.asarray(v_a, dtype=float))


def quat_slerp(q0: ArrayLike, q1: ArrayLike, t: ArrayLike) -> np.ndarray:
    """Spherical linear interpolation (Shoemake 1985) along the shorter arc.

    ``t`` broadcasts against the leading axes; t=0 gives q0 and t=1 gives q1 (or -q1).
    """
    a, b = normalize(q0), normalize(q1)
    t = np.asarray(t, dtype=float)[..., None]
    dot = np.sum(a * b, axis=-1, keepdims=True)
    b = np.where(dot < 0, -b, b)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    sin_theta = np.sin(theta)
    close = sin_theta < 1e-9
    safe = np.where(close, 1.0, sin_theta)
    w0 = np.where(close, 1.0 - t, np.sin((1.0 - t) * theta) / safe)
    w1 = np.where(close, t, np.sin(t * theta) / safe)
    return normalize(w0 * a + w1 * b)


def angle_between_rad(q_a: ArrayLike, q_b: ArrayLike) -> np.ndarray:
    """Angle (radians, in [0, pi]) of the rotation taking orientation a to b."""
    a, b = normalize(q_a), normalize(q_b)
    dot = np.abs(np.sum(a * b, axis=-1))
    # 2*atan2(|cross|, |dot|) is accurate near 0 where 2*acos(dot) is not.
    rel = quat_multiply(quat_conjugate(a), b)
    s = np.linalg.norm(rel[..., 1:], axis=-1)
    return 2.0 * np.arctan2(s, dot)


def angle_between_deg(q_a: ArrayLike, q_b: ArrayLike) -> np.ndarray:
    """Angle (degrees) of the rotation taking orientation a to b (the paper's §3.2 metric)."""
    return np.degrees(angle_between_rad(q_a, q_b))
