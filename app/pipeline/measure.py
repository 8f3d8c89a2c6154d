"""Misregistration measured from the frames (Bajura & Neumann 1995; Holloway 1995).

Real features are found in the video frame itself, so a real recording is measured exactly
like the simulation:

* corners of the held-out tags, as the tag detector reports them;
* grid intersections (full crosses only: not on the board's border, not next to a tag's
  quiet zone or a circle), predicted from the board pose of all detected tags and then
  refined by ``cv2.cornerSubPix`` on the frame; refinement converges to the same crossing
  from a pixel away whatever the seed (the tests check it against the render's truth), so
  the measurement does not inherit the pose it was seeded from. Refinements that move more
  than ``MAX_REFINE_SHIFT_PX`` are dropped.

Drawn features are the overlay's: their exact image positions are the projection of the
virtual grid's 3D points through the variant's pose (``CameraModel.project_from``); the
tests check that the rendered overlay puts them there (<= 0.15 px). The displacement is
reported in pixels and, back-projected onto the board plane (board pose from the frame),
in millimetres; in simulation also the pose error against truth and Holloway's split.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from arreg.calib.registration_error import ErrorStats, holloway_decomposition, pixel_displacement, plane_displacement_m
from arreg.calib import rotations as rot
from arreg.calib.transforms import invert_transform, transform_points
from arreg.tracking.camera.model import CameraModel
from arreg.tracking.landmarks.board_pose import board_pose
from arreg.tracking.landmarks.layout import Fixture

MAX_REFINE_SHIFT_PX = 2.0
BORDER_PX = 8.0


def cross_points(fixture: Fixture) -> np.ndarray:
    """Grid intersections (N, 3), board frame, whose four arms are all printed."""
    return fixture.grid_crossings()


@dataclass(frozen=True)
class Observed:
    """Real features seen in one frame: board points (N, 3), pixels (N, 2), kind (N,) "grid"/"tag",
    and the board pose from all tags (None when no tag was seen)."""

    board_points: np.ndarray
    pixels: np.ndarray
    kind: np.ndarray
    board2cam: np.ndarray | None

    def __len__(self) -> int:
        return len(self.pixels)

    @classmethod
    def empty(cls) -> "Observed":
        return cls(np.zeros((0, 3)), np.zeros((0, 2)), np.zeros(0, dtype="<U4"), None)


class FeatureFinder:
    """Finds the measurement features (see module docstring) in frames of one camera."""

    def __init__(self, fixture: Fixture, camera: CameraModel, holdout_tags):
        self.fixture, self.camera = fixture, camera
        self.holdout = set(holdout_tags)
        self.crosses = cross_points(fixture)
        w = int(min(8, max(4, round(5 * camera.width / 640))))
        self.window = (w, w)

    def observe(self, gray: np.ndarray, detections) -> Observed:
        bp = board_pose(detections, self.fixture, self.camera)
        if bp is None:
            return Observed.empty()
        crosses_cam = transform_points(bp.board2cam, self.crosses)
        pred = self.camera.project(crosses_cam)
        in_cam = crosses_cam[:, 2] > 0
        inside = in_cam & np.all((pred > BORDER_PX) & (pred < np.array(self.camera.size) - 1 - BORDER_PX), axis=1)
        pts, px = self.crosses[inside], pred[inside]
        if len(px):
            criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 0.001)
            ref = cv2.cornerSubPix(gray, px.astype(np.float32).reshape(-1, 1, 2), self.window, (-1, -1),
                                   criteria).reshape(-1, 2).astype(float)
            keep = np.linalg.norm(ref - px, axis=1) <= MAX_REFINE_SHIFT_PX
            pts, px = pts[keep], ref[keep]
        held = [d for d in detections if d.tag_id in self.holdout and d.tag_id in self.fixture.tag_centres_m]
        tag_pts = [self.fixture.tag_corners(d.tag_id) for d in held]
        tag_px = [d.corners_px for d in held]
        all_pts = np.concatenate([pts, *tag_pts]) if tag_pts else pts
        all_px = np.concatenate([px, *tag_px]) if tag_px else px
        kind = np.array(["grid"] * len(pts) + ["tag"] * (len(all_pts) - len(pts)))
        return Observed(all_pts, all_px, kind, bp.board2cam)


def drawn_pixels(camera: CameraModel, cam2world: np.ndarray, board2world: np.ndarray,
                 board_points: np.ndarray) -> np.ndarray:
    """Where the overlay draws board points (N, 3) for a camera pose: pixels (N, 2)."""
    return camera.project_from(invert_transform(cam2world) @ board2world, board_points)


NAN_ROW = {"n_features_measured": 0, "px_mean": np.nan, "px_median": np.nan, "px_max": np.nan, "mm_mean": np.nan,
           "pos_err_mm": np.nan, "ori_err_deg": np.nan, "holloway_pos_px": np.nan, "holloway_ori_px": np.nan}


def measure(observed: Observed, cam2world: np.ndarray | None, camera: CameraModel, board2world: np.ndarray,
            truth_cam2world: np.ndarray | None = None,
            truth_quat_wxyz: np.ndarray | None = None) -> tuple[dict, np.ndarray, np.ndarray]:
    """Per-frame numbers for one variant, plus the per-feature px (N,) and mm (N,) errors.

    ``truth_quat_wxyz``: the quaternion of ``truth_cam2world``'s rotation, when the caller
    measures several variants of one frame (computed here otherwise).
    Returns the ``registration_frames.csv`` fields (NaN where not measurable).
    """
    row = dict(NAN_ROW)
    px_err = mm_err = np.zeros(0)
    if cam2world is None:
        return row, px_err, mm_err
    if truth_cam2world is not None:
        row["pos_err_mm"] = 1000 * float(np.linalg.norm(cam2world[:3, 3] - truth_cam2world[:3, 3]))
        if truth_quat_wxyz is None:
            truth_quat_wxyz = rot.quat_from_matrix(truth_cam2world[:3, :3])
        row["ori_err_deg"] = float(rot.angle_between_deg(rot.quat_from_matrix(cam2world[:3, :3]), truth_quat_wxyz))
    if len(observed) == 0:
        return row, px_err, mm_err
    drawn = drawn_pixels(camera, cam2world, board2world, observed.board_points)
    px_err = pixel_displacement(drawn, observed.pixels)
    mm_err = 1000 * plane_displacement_m(drawn, observed.pixels, observed.board2cam, camera.K, camera.dist)
    s = ErrorStats.of(px_err)
    row.update(n_features_measured=int(len(px_err)), px_mean=s.mean, px_median=s.median, px_max=s.max,
               mm_mean=ErrorStats.of(mm_err).mean)
    if truth_cam2world is not None:
        world = transform_points(board2world, observed.board_points)
        h = holloway_decomposition(world, truth_cam2world, cam2world, camera.K, camera.dist)
        row["holloway_pos_px"] = float(np.mean(h["position"]))
        row["holloway_ori_px"] = float(np.mean(h["orientation"]))
    return row, px_err, mm_err
