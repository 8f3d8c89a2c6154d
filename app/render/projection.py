"""OpenGL clip-space projection from OpenCV intrinsics.

The vertex shader is fed points in OpenCV's camera frame (x right, y down, z forward),
so the view matrix is simply ``world2cam``. The projection maps a camera point to clip
space such that GL window coordinates are ``(u + 0.5, v + 0.5)`` where ``(u, v)`` is
what ``cv2.projectPoints`` gives (without distortion): OpenCV puts pixel centres at
integers, GL at half-integers. GL window y grows upward, image v grows downward; we
keep ``y_window = v + 0.5``, so GL's bottom row is image row 0 and the bytes read back
from the framebuffer are already in image order (top row first). This is the same as
flipping y and reversing the rows, done once.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike


def gl_projection_from_K(K: ArrayLike, width: int, height: int, near: float = 0.01, far: float = 100.0) -> np.ndarray:
    """4×4 projection (row-major, apply as ``P @ [x, y, z, 1]``) for an OpenCV camera matrix.

    Parameters
    ----------
    K : shape (3, 3), pixels. Skew ``K[0, 1]`` is honoured.
    width, height : framebuffer size, pixels.
    near, far : depth range, metres along the optical axis.
    """
    k = np.asarray(K, dtype=float)
    fx, s, cx = k[0]
    fy, cy = k[1, 1], k[1, 2]
    return np.array([
        [2 * fx / width, 2 * s / width, 2 * (cx + 0.5) / width - 1, 0],
        [0, 2 * fy / height, 2 * (cy + 0.5) / height - 1, 0],
        [0, 0, (far + near) / (far - near), -2 * far * near / (far - near)],
        [0, 0, 1, 0],
    ])


def to_gl(matrix: ArrayLike) -> bytes:
    """Bytes of a row-major 4×4 matrix for a GLSL ``mat4`` uniform (column-major, float32)."""
    return np.asarray(matrix, dtype="f4").T.copy().tobytes()
