"""Lens distortion for rendered frames: render an ideal pinhole image, then warp it.

For every output (distorted) pixel, ``cv2.undistortPoints`` (iterated to 1e-9) gives where that pixel's
ray lands in an ideal pinhole image with camera matrix ``K_render``; ``cv2.remap`` then
samples the pinhole render there. The pinhole render is made big enough to hold the
distorted field of view. So a 3D point drawn at ``projectPoints(K_render, 0)`` in the
render ends up at ``projectPoints(K, dist)`` in the output, which is the contract.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from arreg.tracking.camera.model import CameraModel

_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-9)


@dataclass(frozen=True)
class DistortionWarp:
    """Pinhole render geometry plus the remap tables to the distorted camera.

    Attributes
    ----------
    K_render : (3, 3) camera matrix of the ideal render, pixels.
    render_size : (width, height) of the ideal render.
    map_x, map_y : float32 (height, width) of the output camera: render-pixel coordinates.
    """

    K_render: np.ndarray
    render_size: tuple[int, int]
    map_x: np.ndarray
    map_y: np.ndarray

    @classmethod
    def for_camera(cls, camera: CameraModel, supersample: float = 1.0, pad_px: int = 2) -> "DistortionWarp":
        w, h = camera.size
        u, v = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
        pix = np.stack([u.ravel(), v.ravel()], axis=1).reshape(-1, 1, 2)
        # Ideal pixel positions with the camera's own K: where each distorted pixel's ray goes.
        ideal = cv2.undistortPoints(pix, camera.K, camera.dist, R=None, P=camera.K, criteria=_CRITERIA).reshape(-1, 2)
        lo, hi = ideal.min(axis=0), ideal.max(axis=0)
        s = float(supersample)
        k = camera.K * np.array([[s, s, 1], [1, s, 1], [1, 1, 1]])
        k[0, 2] = s * (camera.K[0, 2] - lo[0]) + pad_px
        k[1, 2] = s * (camera.K[1, 2] - lo[1]) + pad_px
        size = (int(math.ceil(s * (hi[0] - lo[0]))) + 2 * pad_px + 1,
                int(math.ceil(s * (hi[1] - lo[1]))) + 2 * pad_px + 1)
        mx = (s * (ideal[:, 0] - lo[0]) + pad_px).reshape(h, w).astype(np.float32)
        my = (s * (ideal[:, 1] - lo[1]) + pad_px).reshape(h, w).astype(np.float32)
        return cls(k, size, mx, my)

    def apply(self, image: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """Distorted image (output camera size) from a pinhole render of ``render_size``
        (written into ``out`` when given: same dtype and channels, output size)."""
        return cv2.remap(image, self.map_x, self.map_y, cv2.INTER_LINEAR, dst=out, borderMode=cv2.BORDER_REPLICATE)
