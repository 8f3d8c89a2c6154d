"""Two-colour circular landmarks (the paper's alternative to tags), found as colour blobs.

A landmark is an outer disc of one colour with an inner dot of another. We threshold each
colour in HSV, keep inner blobs lying inside an outer blob of the expected colour, and
report the inner blob's intensity-weighted centroid. The centroid of a projected circle
is not the projection of its centre (perspective bias), but for 6 mm dots at 0.5 m the
bias is well below the 0.3 px detection noise these serve.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from arreg.tracking.landmarks.layout import Circle, Fixture


@dataclass(frozen=True)
class CircleDetection:
    """``index`` into ``fixture.circles``; ``centre_px`` (2,) in OpenCV pixels; ``area_px``."""

    index: int
    centre_px: np.ndarray
    area_px: float


def _hue_mask(hsv: np.ndarray, rgb: tuple[int, int, int], hue_tol: int = 12, min_sat: int = 90) -> np.ndarray:
    target = cv2.cvtColor(np.uint8([[rgb]]), cv2.COLOR_RGB2HSV)[0, 0].astype(int)
    dh = np.abs(hsv[..., 0].astype(int) - target[0])
    dh = np.minimum(dh, 180 - dh)
    return ((dh <= hue_tol) & (hsv[..., 1] >= min_sat) & (hsv[..., 2] >= 60)).astype(np.uint8)


def detect_circles(image_rgb: np.ndarray, fixture: Fixture, min_area_px: float = 6.0) -> list[CircleDetection]:
    """Circle landmarks in an RGB uint8 frame, at most one per fixture circle.

    A landmark's identity is its (outer, inner) colour pair, so pairs must be distinct on a
    fixture (the default one has four); the largest matching blob wins.
    """
    hsv = cv2.cvtColor(image_rgb, cv2.COLOR_RGB2HSV)
    out = []
    for index, circle in enumerate(fixture.circles):
        outer = cv2.dilate(_hue_mask(hsv, circle.outer_rgb), np.ones((3, 3), np.uint8))
        inner = _hue_mask(hsv, circle.inner_rgb)
        n, labels, stats, _ = cv2.connectedComponentsWithStats(inner)
        best = None
        for k in range(1, n):
            area = stats[k, cv2.CC_STAT_AREA]
            if area < min_area_px:
                continue
            blob = labels == k
            ring = cv2.dilate(blob.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool) & ~blob
            if ring.sum() == 0 or outer[ring].mean() < 0.6:
                continue
            v, u = np.nonzero(blob)
            w = hsv[..., 1][blob].astype(float)
            if best is None or area > best.area_px:
                best = CircleDetection(index, np.array([np.average(u, weights=w), np.average(v, weights=w)]), float(area))
        if best is not None:
            out.append(best)
    return out


def circle_centres(fixture: Fixture) -> np.ndarray:
    """Board-frame centres (C, 3) of the fixture's circles, in ``fixture.circles`` order."""
    return np.array([[*c.centre_m, 0.0] for c in fixture.circles]).reshape(-1, 3)


__all__ = ["Circle", "CircleDetection", "circle_centres", "detect_circles"]
