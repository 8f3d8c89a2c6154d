"""Camera orientation from landmark rays with the camera position held fixed.

The hybrid tracker of State et al. (1996) trusts the (LUT-corrected) magnetic tracker for
the camera *position* and corrects its *orientation* so that the rays to known landmarks
pass through them. With the centre ``c`` fixed, each landmark gives a pair of unit
vectors: the observed ray ``u_i`` in camera coordinates and the direction
``d_i = (X_i - c) / |X_i - c|`` in world coordinates. The camera rotation is then

* 0 landmarks: the tracker's;
* 1 landmark: the tracker's, turned by the smallest rotation that takes the tracker-predicted
  ray ``R_t u`` onto ``d`` (the twist about that ray stays the tracker's);
* >= 2 landmarks: the solution of Wahba's problem
  :math:`\\min_R \\sum_i w_i \\lVert d_i - R u_i \\rVert^2` (Kabsch via SVD).
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from arreg.calib.averaging import project_to_rotation


def unit(v: ArrayLike) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def smallest_rotation(a: ArrayLike, b: ArrayLike) -> np.ndarray:
    """Rotation matrix of least angle taking unit vector ``a`` onto unit vector ``b``."""
    a, b = unit(a), unit(b)
    axis = np.cross(a, b)
    s, c = np.linalg.norm(axis), float(np.dot(a, b))
    if s < 1e-12:
        if c > 0:
            return np.eye(3)
        # antiparallel: half turn about any axis perpendicular to a
        perp = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
        perp = unit(perp)
        return 2.0 * np.outer(perp, perp) - np.eye(3)
    k = axis / s
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + s * kx + (1 - c) * kx @ kx


def wahba_rotation(rays_cam: ArrayLike, dirs_world: ArrayLike, weights: ArrayLike | None = None) -> np.ndarray:
    """``R_cam2world`` minimising the weighted squared distance between ``R u_i`` and ``d_i``."""
    u, d = unit(rays_cam), unit(dirs_world)
    if len(u) < 2:
        raise ValueError("Wahba's problem needs at least two rays")
    w = np.ones(len(u)) if weights is None else np.asarray(weights, dtype=float)
    return project_to_rotation((d * w[:, None]).T @ u)


def correct_orientation(cam_position_world: ArrayLike, cam2world_rotation_tracker: ArrayLike,
                        rays_cam: ArrayLike, landmarks_world: ArrayLike,
                        weights: ArrayLike | None = None) -> np.ndarray:
    """Corrected ``cam2world`` rotation (3, 3) for 0, 1 or more landmark rays (see module doc)."""
    r_t = np.asarray(cam2world_rotation_tracker, dtype=float)
    u = np.asarray(rays_cam, dtype=float).reshape(-1, 3)
    x = np.asarray(landmarks_world, dtype=float).reshape(-1, 3)
    if len(u) != len(x):
        raise ValueError(f"{len(u)} rays but {len(x)} landmarks")
    if len(u) == 0:
        return r_t.copy()
    d = unit(x - np.asarray(cam_position_world, dtype=float))
    if len(u) == 1:
        return smallest_rotation(r_t @ unit(u[0]), d[0]) @ r_t
    return wahba_rotation(u, d, weights)
