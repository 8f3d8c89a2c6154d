"""Tag detection on the part of the frame where the tracker says the tags are.

The AprilTag detector's cost grows with the pixels it searches; the fixture's tags cover a
fraction of the frame. :class:`RoiDetector` projects every tag corner through the camera
pose predicted from the (uncorrected) tracker reading, crops the bounding box grown by
``margin_px`` (room for the raw tracker's error) and detects there. It falls back to the
whole frame, so a bad prediction costs time, never landmarks, when:

* there is no prediction (no tracker pose), or some corner is behind the camera;
* the crop would cover more than ``max_fraction`` of the frame (no gain);
* the crop finds no tag, or a tag with a corner within ``EDGE_MARGIN_PX`` of a crop side
  that is not the frame's own border (the prediction cut a tag: the cut corner would be
  wrong, :mod:`arreg.app.pipeline.hybrid`);
* the found corners lie further than ``margin_px - EDGE_MARGIN_PX`` from their predicted
  pixels: the prediction was off by more than the margin allows, so a tag may lie wholly
  outside the crop (the board is rigid: every tag shares roughly one offset);
* the camera has lens distortion (the detector undistorts the whole frame first).

The crop's origin is a multiple of ``ALIGN_PX`` so the detector's decimation and threshold
tiles fall on the same pixels as in the whole frame, so the crop's corners agree with a
whole-frame detection's (the tests check 1e-3 px).
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from arreg.app.pipeline.hybrid import EDGE_MARGIN_PX
from arreg.calib.transforms import invert_transform, transform_points
from arreg.tracking.camera.model import CameraModel
from arreg.tracking.landmarks.apriltags import TagDetection, TagDetector
from arreg.tracking.landmarks.layout import Fixture

ALIGN_PX = 24  # a multiple of every decimation the pipeline uses (2, 3, 4) times the 4-px threshold tile


class RoiDetector:
    """Parameters
    ----------
    detector : the whole-frame detector (its settings are used for the crop too).
    camera : the pipeline's camera model; fixture, board2world : where the tags are (world frame).
    margin_px : growth of the predicted box on every side, pixels (at 640 px wide; scaled with width).
    max_fraction : largest crop, as a fraction of the frame's area, still worth cropping.
    """

    def __init__(self, detector: TagDetector, camera: CameraModel, fixture: Fixture, board2world: np.ndarray,
                 margin_px: float = 64.0, max_fraction: float = 0.85):
        self.detector, self.camera = detector, camera
        self.tag_ids, corners = fixture.all_tag_corners()
        self.corners_world = transform_points(board2world, corners.reshape(-1, 3))
        self.margin_px = margin_px * camera.width / 640
        self.max_fraction = max_fraction
        self.crops = self.fallbacks = 0

    def predict(self, cam2world: np.ndarray | None) -> np.ndarray | None:
        """Predicted pixels (T*4, 2) of every tag corner (ids ascending), or None."""
        if cam2world is None or not np.all(np.isfinite(cam2world)) or self.camera.has_distortion:
            return None
        corners_cam = transform_points(invert_transform(cam2world), self.corners_world)
        if np.any(corners_cam[:, 2] <= 0):
            return None
        return self.camera.project(corners_cam)

    def roi(self, cam2world: np.ndarray | None) -> tuple[int, int, int, int] | None:
        """Crop ``(x0, y0, x1, y1)`` (x1, y1 exclusive) for a predicted pose, or None (whole frame)."""
        return self._box(self.predict(cam2world))

    def _box(self, px: np.ndarray | None) -> tuple[int, int, int, int] | None:
        """:meth:`roi` of the predicted corner pixels."""
        if px is None:
            return None
        w, h = self.camera.size
        lo = np.floor((px.min(axis=0) - self.margin_px) / ALIGN_PX) * ALIGN_PX
        hi = np.ceil(px.max(axis=0) + self.margin_px)
        x0, y0 = (int(v) for v in np.clip(lo, 0, [w, h]))
        x1, y1 = (int(v) for v in np.clip(hi, 0, [w, h]))
        if x1 - x0 < 32 or y1 - y0 < 32 or (x1 - x0) * (y1 - y0) > self.max_fraction * w * h:
            return None
        return x0, y0, x1, y1

    def detect(self, gray: np.ndarray, cam2world: np.ndarray | None) -> list[TagDetection]:
        """Tags in the gray (H, W) frame, searched in the predicted crop first."""
        predicted = self.predict(cam2world)
        box = self._box(predicted)
        if box is not None:
            found = self._in_crop(gray, box)
            if found is not None and self._prediction_held(found, predicted):
                self.crops += 1
                return found
        self.fallbacks += 1
        return self.detector.detect(gray, self.camera)

    def _prediction_held(self, found: list[TagDetection], predicted: np.ndarray) -> bool:
        rows = {tag_id: k for k, tag_id in enumerate(self.tag_ids)}
        if any(d.tag_id not in rows for d in found):
            return False
        err = [np.abs(d.corners_px - predicted[4 * rows[d.tag_id]:4 * rows[d.tag_id] + 4]).max() for d in found]
        return max(err) <= self.margin_px - EDGE_MARGIN_PX

    def _in_crop(self, gray: np.ndarray, box) -> list[TagDetection] | None:
        x0, y0, x1, y1 = box
        dets = self.detector.detect(np.ascontiguousarray(gray[y0:y1, x0:x1]))
        if not dets:
            return None
        h, w = gray.shape
        # sides of the crop inside the frame: a tag touching one was cut by the prediction
        inner_lo = np.array([x0 > 0, y0 > 0]) * EDGE_MARGIN_PX
        inner_hi = np.array([x1 - x0, y1 - y0]) - 1 - np.array([x1 < w, y1 < h]) * EDGE_MARGIN_PX
        off = np.array([x0, y0], float)
        out = []
        for d in dets:
            if np.any((d.corners_px < inner_lo) | (d.corners_px > inner_hi)):
                return None
            out.append(replace(d, corners_px=d.corners_px + off, centre_px=d.centre_px + off))
        return out
