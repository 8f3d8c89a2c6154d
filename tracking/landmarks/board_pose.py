"""Camera pose from detected tags: per tag (IPPE_SQUARE) and for the whole board (PnP).

Poses are ``tag2cam`` / ``board2cam`` (4, 4), metres, OpenCV camera frame.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from arreg.calib.transforms import transform_from
from arreg.tracking.camera.model import CameraModel
from arreg.tracking.landmarks.apriltags import TagDetection
from arreg.tracking.landmarks.layout import Fixture


@dataclass(frozen=True)
class BoardPose:
    """Result of :func:`board_pose`.

    Attributes
    ----------
    board2cam : (4, 4).
    rms_px : reprojection RMS over all corners used, pixels.
    ids : tag ids used (T,); object_points (T*4, 3) board metres; image_points (T*4, 2) px.
    """

    board2cam: np.ndarray
    rms_px: float
    ids: np.ndarray
    object_points: np.ndarray
    image_points: np.ndarray


def _to_matrix(rvec: np.ndarray, tvec: np.ndarray) -> np.ndarray:
    return transform_from(cv2.Rodrigues(np.asarray(rvec, float).reshape(3))[0], np.asarray(tvec, float).reshape(3))


def correspondences(detections: list[TagDetection], fixture: Fixture) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(ids (T,), board points (T*4, 3), pixels (T*4, 2))`` for the detected tags the fixture knows."""
    known = [d for d in detections if d.tag_id in fixture.tag_centres_m]
    if not known:
        return np.zeros(0, int), np.zeros((0, 3)), np.zeros((0, 2))
    obj = np.concatenate([fixture.tag_corners(d.tag_id) for d in known])
    img = np.concatenate([d.corners_px for d in known])
    return np.array([d.tag_id for d in known]), obj, img


def tag_pose(detection: TagDetection, tag_size_m: float, camera: CameraModel) -> tuple[np.ndarray, float]:
    """``(tag2cam (4, 4), reprojection RMS px)`` of one tag by ``SOLVEPNP_IPPE_SQUARE``.

    Tag frame: centre of the tag, x right, y up as printed, z out of the print.
    """
    half = tag_size_m / 2
    obj = np.array([[-half, half, 0], [half, half, 0], [half, -half, 0], [-half, -half, 0]])
    ok, rvec, tvec = cv2.solvePnP(obj, detection.corners_px, camera.K, camera.dist, flags=cv2.SOLVEPNP_IPPE_SQUARE)
    if not ok:
        raise ValueError(f"IPPE_SQUARE failed for tag {detection.tag_id}")
    proj, _ = cv2.projectPoints(obj, rvec, tvec, camera.K, camera.dist)
    rms = float(np.sqrt(np.mean(np.sum((proj.reshape(-1, 2) - detection.corners_px) ** 2, axis=1))))
    return _to_matrix(rvec, tvec), rms


def board_pose(detections: list[TagDetection], fixture: Fixture, camera: CameraModel,
               min_tags: int = 1) -> BoardPose | None:
    """``board2cam`` from every detected tag's corners (None if fewer than ``min_tags``).

    Seeded by IPPE on the largest tag, then iterative Levenberg-Marquardt over all corners.
    """
    ids, obj, img = correspondences(detections, fixture)
    if len(ids) < max(1, min_tags):
        return None
    if len(ids) == 1:
        seed = tag_pose(next(d for d in detections if d.tag_id == ids[0]), fixture.tag_size_m, camera)[0]
        seed[:3, 3] += seed[:3, :3] @ -np.append(fixture.tag_centres_m[ids[0]], 0.0)
    else:
        ok, rvec, tvec = cv2.solvePnP(obj, img, camera.K, camera.dist, flags=cv2.SOLVEPNP_SQPNP)
        seed = _to_matrix(rvec, tvec)
    rvec0 = cv2.Rodrigues(seed[:3, :3])[0]
    rvec, tvec = cv2.solvePnPRefineLM(obj, img, camera.K, camera.dist, rvec0, seed[:3, 3].reshape(3, 1).copy())
    proj, _ = cv2.projectPoints(obj, rvec, tvec, camera.K, camera.dist)
    rms = float(np.sqrt(np.mean(np.sum((proj.reshape(-1, 2) - img) ** 2, axis=1))))
    return BoardPose(_to_matrix(rvec, tvec), rms, ids, obj, img)
