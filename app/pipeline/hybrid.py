"""Per-frame camera pose corrections from the detected landmarks (State et al. 1996).

Which features do what (fixed here, once): the corners of every detected tag whose id is
NOT in ``holdout_tags`` are correction landmarks; the held-out tags' corners and every grid
intersection are never used for correction, only for measuring (:mod:`arreg.app.pipeline.measure`).
A tag whose corners come within ``EDGE_MARGIN_PX`` of the image border is not used at all
(:func:`usable_detections`, applied before correction and measurement): a tag cut by the
border still decodes, with the cut corner snapped to the wrong place, a few pixels inside the
border and far from the truth (benchmarks/RESULTS.md).

* :func:`hybrid_pose`: the paper's hybrid, via :func:`arreg.calib.ray_alignment.correct_orientation`:
  position from the (corrected) tracker, orientation turned so the rays to 1 landmark
  (smallest rotation) or >= 2 landmarks (Wahba/Kabsch) pass through them;
* :func:`pnp_pose`: full 6-DOF pose by iterative PnP seeded by the tracker pose;
* :func:`vision_pose`: pose from the landmarks alone (no tracker); needs one whole tag.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from arreg.calib.ray_alignment import correct_orientation
from arreg.calib.transforms import invert_transform, transform_from, transform_points
from arreg.tracking.camera.model import CameraModel
from arreg.tracking.landmarks.apriltags import TagDetection
from arreg.tracking.landmarks.board_pose import board_pose, correspondences
from arreg.tracking.landmarks.layout import Fixture

EDGE_MARGIN_PX = 10.0


@dataclass(frozen=True)
class Landmarks:
    """Correction landmarks of one frame: board points (N, 3) and their pixels (N, 2)."""

    tag_ids: np.ndarray
    board_points: np.ndarray
    pixels: np.ndarray
    detections: list

    def __len__(self) -> int:
        return len(self.pixels)


def near_edge(pixels: np.ndarray, camera: CameraModel, margin_px: float = EDGE_MARGIN_PX) -> bool:
    p = np.asarray(pixels, float)
    return bool(np.any((p < margin_px) | (p > np.array(camera.size) - 1 - margin_px)))


def usable_detections(detections: list[TagDetection], camera: CameraModel) -> list[TagDetection]:
    """Detections whose corners all lie ``EDGE_MARGIN_PX`` or more inside the image
    (:func:`near_edge` for every tag at once)."""
    if not detections:
        return []
    corners = np.array([d.corners_px for d in detections], float)
    near = np.any((corners < EDGE_MARGIN_PX) | (corners > np.array(camera.size) - 1 - EDGE_MARGIN_PX), axis=(1, 2))
    return [d for d, cut in zip(detections, near.tolist()) if not cut]


def correction_landmarks(detections: list[TagDetection], fixture: Fixture, camera: CameraModel,
                         holdout_tags) -> Landmarks:
    """The corners usable for correction (see the module docstring)."""
    hold = set(holdout_tags)
    use = [d for d in usable_detections(detections, camera) if d.tag_id not in hold]
    ids, obj, img = correspondences(use, fixture)
    return Landmarks(ids, obj, img, use)


def rays_cam(pixels: np.ndarray, camera: CameraModel) -> np.ndarray:
    """Unit-free rays (N, 3) in the camera frame through pixels (N, 2), distortion removed."""
    xy = cv2.undistortPoints(np.asarray(pixels, np.float64).reshape(-1, 1, 2), camera.K, camera.dist).reshape(-1, 2)
    return np.column_stack([xy, np.ones(len(xy))])


def hybrid_pose(cam2world: np.ndarray, landmarks: Landmarks, board2world: np.ndarray,
                camera: CameraModel) -> np.ndarray:
    """``cam2world`` with the position kept and the rotation corrected from 0, 1 or more landmarks."""
    if len(landmarks) == 0:
        return cam2world.copy()
    world = transform_points(board2world, landmarks.board_points)
    r = correct_orientation(cam2world[:3, 3], cam2world[:3, :3], rays_cam(landmarks.pixels, camera), world)
    return transform_from(r, cam2world[:3, 3])


def pnp_pose(cam2world: np.ndarray, landmarks: Landmarks, board2world: np.ndarray,
             camera: CameraModel) -> np.ndarray | None:
    """``cam2world`` by Levenberg-Marquardt PnP over the landmarks seeded by ``cam2world``;
    None with fewer than 4 landmark points (one whole tag)."""
    if len(landmarks) < 4:
        return None
    board2cam = invert_transform(cam2world) @ board2world
    rvec = cv2.Rodrigues(board2cam[:3, :3])[0]
    tvec = board2cam[:3, 3].reshape(3, 1).copy()
    rvec, tvec = cv2.solvePnPRefineLM(landmarks.board_points, landmarks.pixels, camera.K, camera.dist, rvec, tvec)
    refined = transform_from(cv2.Rodrigues(rvec)[0], tvec.reshape(3))
    return board2world @ invert_transform(refined)


def vision_pose(landmarks: Landmarks, fixture: Fixture, board2world: np.ndarray,
                camera: CameraModel) -> np.ndarray | None:
    """``cam2world`` from the landmarks alone (board pose by PnP), or None without a whole tag."""
    if len(landmarks) < 4:
        return None
    bp = board_pose(landmarks.detections, fixture, camera)
    return None if bp is None else board2world @ invert_transform(bp.board2cam)
