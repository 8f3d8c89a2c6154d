"""The two OpenIGTLink bodies a tracker sends, as a pose in the sender's units.

* **TRANSFORM**: 12 big-endian float32, the upper 3x4 of the 4x4 matrix column by column:
  ``R11 R21 R31 R12 R22 R32 R13 R23 R33 TX TY TZ``.
* **POSITION**: ``X Y Z`` then the quaternion **scalar last** ``OX OY OZ W`` (28 bytes), or
  ``OX OY OZ`` only (24 bytes, ``W >= 0`` implied), or no orientation at all (12 bytes).
  This is the one place where OpenIGTLink's scalar-last order becomes arreg's ``(w, x, y, z)``.

(pyigtl 0.3.4's ``PositionMessage`` is not this body: it packs 152-byte POINT-like
records with names and colours, so it is neither used nor trusted here.)

A message is a float32 rounding of the sender's pose (~1e-7 relative); a TRANSFORM whose
rotation is not one within :data:`RIGID_TOL` (orthonormal, determinant +1, finite) is
garbage a sender computed, not a pose, and :func:`rigid` says so.
"""
from __future__ import annotations

import numpy as np

#: max |R^T R - I| and |det R - 1| of a rotation: float32 rounding is ~1e-7, a rotation
#: a sender composed in float32 a few 1e-6; an affine or scaled matrix is far outside
RIGID_TOL = 1e-3
_F32 = np.dtype(">f4")


def transforms_content(contents: list[bytes]) -> tuple[np.ndarray, np.ndarray]:
    """``(R (N, 3, 3), t (N, 3))`` of N TRANSFORM bodies, float64, t in the sender's units."""
    v = np.frombuffer(b"".join(contents), _F32).reshape(-1, 12).astype(float)
    return v[:, :9].reshape(-1, 3, 3).transpose(0, 2, 1), v[:, 9:12]


def transform_content(content: bytes) -> tuple[np.ndarray, np.ndarray]:
    """``(R (3, 3), t (3,))`` of one TRANSFORM body."""
    r, t = transforms_content([content])
    return r[0], t[0]


def position_content(content: bytes) -> tuple[np.ndarray, np.ndarray | None]:
    """``(t (3,), q_wxyz (4,) or None)`` of a POSITION body, t in the sender's units.

    The quaternion comes as sent (not normalised: :func:`unit_quaternion` judges it)."""
    v = np.frombuffer(content, _F32, len(content) // 4).astype(float)
    if len(v) == 3:
        return v, None
    if len(v) == 6:  # OX OY OZ: the sender dropped W >= 0
        w = np.sqrt(max(0.0, 1.0 - float(v[3:6] @ v[3:6])))
        return v[:3], np.array([w, *v[3:6]])
    return v[:3], np.array([v[6], v[3], v[4], v[5]])


def rigid_mask(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    """(N,) bool: ``rotation[i]`` (N, 3, 3) is a rotation matrix within :data:`RIGID_TOL` and
    ``rotation[i]``, ``translation[i]`` (N, 3) are finite."""
    finite = np.isfinite(rotation).all(axis=(1, 2)) & np.isfinite(translation).all(axis=1)
    r = np.where(finite[:, None, None], rotation, 0.0)  # NaN-free, so the checks raise no warnings
    off = np.abs(r.transpose(0, 2, 1) @ r - np.eye(3)).max(axis=(1, 2))
    return finite & (off <= RIGID_TOL) & (np.abs(np.linalg.det(r) - 1.0) <= RIGID_TOL)


def rigid(rotation: np.ndarray, translation: np.ndarray) -> bool:
    """:func:`rigid_mask` of one ``rotation`` (3, 3) and ``translation`` (3,)."""
    return bool(rigid_mask(rotation[None], np.asarray(translation)[None])[0])


def unit_quaternion(q_wxyz: np.ndarray, translation: np.ndarray) -> bool:
    """True when ``q_wxyz`` has unit norm within :data:`RIGID_TOL` and all is finite."""
    if not (np.all(np.isfinite(q_wxyz)) and np.all(np.isfinite(translation))):
        return False
    return bool(abs(np.linalg.norm(q_wxyz) - 1.0) <= RIGID_TOL)
