"""AprilTag (tag36h11) detection with pyapriltags, corners in OpenCV's pixel convention.

Why pyapriltags: on rendered 640x480 frames with blur and noise its corners are the most
accurate of the bindings compared (pupil_apriltags, cv2.aruco; the figures are in
``benchmarks/RESULTS.md``) at a detection time that fits a frame; our own corner error is
printed by ``tests/tracking/landmarks``.

Conventions fixed here, once:

* the AprilTag C library puts pixel centres at +0.5 (AprilRobotics/apriltag#121);
  OpenCV at integers, so 0.5 px is subtracted from every corner and centre;
* corners are returned TL, TR, BR, BL of the tag as printed (tag frame ``(-L/2, L/2)``,
  ``(L/2, L/2)``, ``(L/2, -L/2)``, ``(-L/2, -L/2)``), the order ``SOLVEPNP_IPPE_SQUARE``
  wants and :mod:`arreg.tracking.landmarks.layout` lists; pyapriltags' own order is
  BL, BR, TR, TL, so we reverse it;
* AprilTag fits straight lines to tag edges, which lens distortion bends: given a
  distorted :class:`CameraModel`, we detect in the undistorted image (same K) and map the
  corners back through the distortion, which brings a distorted camera's corner error close
  to a pinhole camera's (figures in ``benchmarks/RESULTS.md``).
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import pyapriltags

from arreg.tracking.camera.model import CameraModel

# pyapriltags index of our TL, TR, BR, BL
_TO_TL_TR_BR_BL = [3, 2, 1, 0]
APRILTAG_PIXEL_OFFSET = 0.5


@dataclass(frozen=True)
class TagDetection:
    """One detected tag.

    Attributes
    ----------
    tag_id : tag36h11 id.
    corners_px : shape (4, 2), TL, TR, BR, BL, OpenCV pixels.
    centre_px : shape (2,), OpenCV pixels.
    decision_margin : detector's confidence (higher is better).
    hamming : corrected bit errors.
    """

    tag_id: int
    corners_px: np.ndarray
    centre_px: np.ndarray
    decision_margin: float
    hamming: int


class TagDetector:
    """A reusable pyapriltags detector (building one costs more than a detection).

    Parameters
    ----------
    decimate : quad_decimate; 2 halves the search image, corners are still refined at full size.
    threads : detector threads.
    max_hamming : reject detections with more corrected bit errors than this.
    min_margin : reject detections with a smaller decision margin.
    border_px : reject tags with a corner closer than this to the image edge: a tag cut by
        the edge still decodes sometimes, with its hidden corner extrapolated pixels away.
    """

    def __init__(self, family: str = "tag36h11", decimate: float = 2.0, threads: int = 2,
                 max_hamming: int = 1, min_margin: float = 20.0, sharpening: float = 0.25, border_px: float = 3.0):
        self._detector = pyapriltags.Detector(families=family, nthreads=threads, quad_decimate=decimate,
                                              refine_edges=1, decode_sharpening=sharpening)
        self.max_hamming, self.min_margin, self.border_px = max_hamming, min_margin, border_px
        self._undistort: tuple[CameraModel, np.ndarray, np.ndarray] | None = None

    def _undistorted(self, gray: np.ndarray, camera: CameraModel) -> np.ndarray:
        if self._undistort is None or self._undistort[0] is not camera:
            mx, my = cv2.initUndistortRectifyMap(camera.K, camera.dist, None, camera.K, camera.size, cv2.CV_32FC1)
            self._undistort = (camera, mx, my)
        return cv2.remap(gray, self._undistort[1], self._undistort[2], cv2.INTER_LINEAR)

    def detect(self, image: np.ndarray, camera: CameraModel | None = None) -> list[TagDetection]:
        """Tags in a uint8 gray (H, W) or RGB (H, W, 3) image, sorted by id.

        Pass the ``camera`` when it has lens distortion (see the module docstring).
        """
        gray = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)
        distorted = camera is not None and camera.has_distortion
        if distorted:
            gray = self._undistorted(gray, camera)
        kept = [d for d in self._detector.detect(np.ascontiguousarray(gray, dtype=np.uint8))
                if d.hamming <= self.max_hamming and d.decision_margin >= self.min_margin]
        if not kept:
            return []
        pts = np.concatenate([np.vstack([np.asarray(d.corners, float)[_TO_TL_TR_BR_BL], d.center]) for d in kept])
        pts -= APRILTAG_PIXEL_OFFSET
        if distorted:
            rays = np.column_stack([pts, np.ones(len(pts))]) @ np.linalg.inv(camera.K).T
            pts = camera.project(rays)
        pts = pts.reshape(len(kept), 5, 2)
        h, w = gray.shape
        lo, hi = self.border_px, np.array([w - 1, h - 1]) - self.border_px
        out = [TagDetection(int(d.tag_id), p[:4].copy(), p[4].copy(), float(d.decision_margin), int(d.hamming))
               for d, p in zip(kept, pts) if np.all((p[:4] >= lo) & (p[:4] <= hi))]
        return sorted(out, key=lambda t: t.tag_id)
