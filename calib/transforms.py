"""Rigid transforms named by their frames.

``a2b`` maps coordinates in frame *a* into frame *b* (OpenCV's ``R_gripper2base``,
pytransform3d's ``A2B``). Two representations:

* 4×4 homogeneous matrices, batched ``(..., 4, 4)``, for hot paths;
* :class:`Pose`, a small dataclass (position in metres, quaternion ``(w, x, y, z)``,
  source and destination frame names) for boundaries. ``b2c @ a2b`` gives ``a2c`` and
  refuses to compose mismatched frames.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from arreg.calib import rotations as rot


def transform_from(rotation_a2b: ArrayLike, translation_a2b: ArrayLike) -> np.ndarray:
    """4×4 transform(s) from rotation matrices (..., 3, 3) and translations (..., 3)."""
    r = np.asarray(rotation_a2b, dtype=float)
    t = np.asarray(translation_a2b, dtype=float)
    shape = np.broadcast_shapes(r.shape[:-2], t.shape[:-1])
    out = np.zeros(shape + (4, 4))
    out[..., :3, :3] = r
    out[..., :3, 3] = t
    out[..., 3, 3] = 1.0
    return out


def transform_from_pq(position_m: ArrayLike, quat_wxyz: ArrayLike) -> np.ndarray:
    """4×4 transform(s) from positions (..., 3) and quaternions (..., 4)."""
    return transform_from(rot.matrix_from_quat(quat_wxyz), position_m)


def pq_from_transform(a2b: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """(position (..., 3), quaternion (..., 4)) of 4×4 transform(s)."""
    m = np.asarray(a2b, dtype=float)
    return m[..., :3, 3].copy(), rot.quat_from_matrix(m[..., :3, :3])


def invert_transform(a2b: ArrayLike) -> np.ndarray:
    """``b2a`` from ``a2b`` using the rigid-body structure (no general inverse)."""
    m = np.asarray(a2b, dtype=float)
    r_t = np.swapaxes(m[..., :3, :3], -1, -2)
    t = -np.einsum("...ij,...j->...i", r_t, m[..., :3, 3])
    return transform_from(r_t, t)


def transform_points(a2b: ArrayLike, points_a: ArrayLike) -> np.ndarray:
    """Points (..., 3) in frame a, expressed in frame b."""
    m = np.asarray(a2b, dtype=float)
    p = np.asarray(points_a, dtype=float)
    return np.einsum("...ij,...j->...i", m[..., :3, :3], p) + m[..., :3, 3]


@dataclass(frozen=True)
class Pose:
    """Pose of frame ``src`` in frame ``dst``: maps ``src`` coordinates into ``dst``.

    Parameters
    ----------
    position_m : shape (3,), origin of ``src`` expressed in ``dst``, metres.
    quat_wxyz : shape (4,), unit quaternion rotating ``src`` vectors into ``dst``.
    src, dst : frame names, e.g. ``"receiver"``, ``"transmitter"``.
    """

    position_m: np.ndarray
    quat_wxyz: np.ndarray
    src: str
    dst: str

    def __post_init__(self) -> None:
        p = np.asarray(self.position_m, dtype=float).reshape(3)
        q = rot.normalize(np.asarray(self.quat_wxyz, dtype=float).reshape(4))
        object.__setattr__(self, "position_m", p)
        object.__setattr__(self, "quat_wxyz", q)

    @property
    def name(self) -> str:
        return f"{self.src}2{self.dst}"

    @classmethod
    def identity(cls, frame: str) -> "Pose":
        return cls(np.zeros(3), rot.IDENTITY_WXYZ, frame, frame)

    @classmethod
    def from_matrix(cls, a2b: ArrayLike, src: str, dst: str) -> "Pose":
        p, q = pq_from_transform(a2b)
        return cls(p, q, src, dst)

    def as_matrix(self) -> np.ndarray:
        return transform_from_pq(self.position_m, self.quat_wxyz)

    def inverse(self) -> "Pose":
        q_inv = rot.quat_conjugate(self.quat_wxyz)
        return Pose(-rot.rotate(q_inv, self.position_m), q_inv, self.dst, self.src)

    def __matmul__(self, other: "Pose") -> "Pose":
        """``b2c @ a2b -> a2c``; raises if ``other.dst != self.src``."""
        if not isinstance(other, Pose):
            return NotImplemented
        if other.dst != self.src:
            raise ValueError(f"cannot compose {self.name} @ {other.name}: "
                             f"{other.name} ends in {other.dst!r}, {self.name} starts in {self.src!r}")
        q = rot.quat_multiply(self.quat_wxyz, other.quat_wxyz)
        p = rot.rotate(self.quat_wxyz, other.position_m) + self.position_m
        return Pose(p, q, other.src, self.dst)

    def apply(self, points_src: ArrayLike) -> np.ndarray:
        """Points (..., 3) in ``src`` expressed in ``dst``."""
        return rot.rotate(self.quat_wxyz, points_src) + self.position_m
