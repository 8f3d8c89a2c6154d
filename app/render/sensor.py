"""What a real camera does to the ideal render: exposure, optical blur, sensor noise.

Applied to a float image in linear-ish 0..255 units, then quantised to uint8 like a
video frame. Noise is shot noise (variance proportional to signal) plus read noise.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class SensorModel:
    """Parameters
    ----------
    exposure : gain on the ideal image (1 = as rendered; > 1 clips highlights).
    blur_sigma_px : Gaussian optical blur, pixels (0 = none).
    read_noise : standard deviation of additive noise, grey levels.
    shot_noise : variance per grey level of signal (Poisson-like), grey levels.
    """

    exposure: float = 1.0
    blur_sigma_px: float = 0.0
    read_noise: float = 0.0
    shot_noise: float = 0.0

    def apply(self, image: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """uint8 frame of the same shape as ``image`` (uint8)."""
        img = image.astype(np.float32) * self.exposure
        if self.blur_sigma_px > 0:
            img = cv2.GaussianBlur(img, (0, 0), self.blur_sigma_px)
        if self.read_noise > 0 or self.shot_noise > 0:
            sigma = np.sqrt(self.read_noise ** 2 + self.shot_noise * np.clip(img, 0, None))
            img = img + sigma * rng.standard_normal(img.shape, dtype=np.float32)
        return np.clip(img + 0.5, 0, 255).astype(np.uint8)


def motion_blur(render, poses_world2cam: np.ndarray) -> np.ndarray:
    """Average of ``render(world2cam)`` over poses (K, 4, 4) sampled during the exposure."""
    acc = None
    for pose in poses_world2cam:
        frame = render(pose).astype(np.float32)
        acc = frame if acc is None else acc + frame
    return np.clip(acc / len(poses_world2cam) + 0.5, 0, 255).astype(np.uint8)
