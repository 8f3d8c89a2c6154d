"""The dynamic-distortion flag: does this frame's corrected tracker reading still hold?

Per frame, two independent estimates of the receiver's position in the transmitter frame:

* the corrected tracker reading ``p_t`` of the run's first correction model (``raw`` when the
  run has none), with that model's calibrated 95 % bound ``b`` on its remaining error
  (:mod:`arreg.calib.correction.error_bound`);
* the landmark pose ``p_v``: the camera pose by Levenberg-Marquardt PnP over the frame's
  correction landmarks, seeded by the corrected tracker pose, carried through
  ``cam2receiver`` to the receiver; its own 95 % radius ``v`` comes from the PnP covariance
  ``sigma^2 (J^T J)^-1`` (``J`` the reprojection Jacobian, ``sigma`` the reprojection residual's
  RMS, at least :data:`REPROJECTION_FLOOR_PX`), propagated to the receiver position:
  ``v = sqrt(chi2_3(0.95) * largest eigenvalue)``.

The frame is flagged ``distortion`` when ``|p_t - p_v| > b + v``. Why the sum: if the tracker
reading is within its bound and the landmark pose within its radius, the triangle inequality
keeps their disagreement within ``b + v``; a larger disagreement means at least one of them
broke, and the landmark pose does not see the magnetic field. The test uses this frame's
numbers only, so a flag is never late by construction (no hysteresis, no smoothing).

A model without a bound (an old model file, ``bound=False``) uses
:data:`NO_BOUND_TRACKER_M` (3 mm: a little above the 95 % error of a table corrected in the
paper's lab, ~1-2.5 mm in ``benchmarks/RESULTS.md``) in place of ``b``; the run says so once. A
frame without a corrected reading (dropout, outside the table) or without one whole tag of
landmarks is not tested (its other flags say why). Figures: ``benchmarks/RESULTS.md``
("Dynamic-distortion flag").
"""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass

import cv2
import numpy as np

from arreg.app.pipeline.hybrid import Landmarks
from arreg.app.pipeline.tracker_stream import OK, FrameReading
from arreg.calib.transforms import invert_transform, transform_from_pq

DISTORTION = "distortion"
CHI3_95 = math.sqrt(7.814727903251178)  # sqrt of the chi-square(3 dof) 95 % quantile: a 3-D 95 % radius
REPROJECTION_FLOOR_PX = 0.1  # corner noise of a real detector; a PnP fit on 16 corners can look tighter
NO_BOUND_TRACKER_M = 3e-3
MIN_LANDMARK_POINTS = 4  # one whole tag


def _warn(line: str) -> None:
    print(f"arreg: warning: {line}", file=sys.stderr)


@dataclass(frozen=True)
class DistortionCheck:
    """One frame's test (metres): ``disagreement_m`` = ``|p_t - p_v|``, ``bound_m`` (the
    tracker's 95 % bound, or :data:`NO_BOUND_TRACKER_M`), ``landmark95_m`` (the landmark
    pose's 95 % radius), ``threshold_m`` = their sum, ``flagged``; ``corrected_m`` (3,) the
    corrected receiver position the test judged."""

    disagreement_m: float
    bound_m: float
    landmark95_m: float
    threshold_m: float
    flagged: bool
    corrected_m: np.ndarray


def landmark_receiver(seed_cam2world: np.ndarray, landmarks: Landmarks, board2world: np.ndarray, camera,
                      cam2receiver: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """The receiver position (3,) m in the world (transmitter) frame from the landmarks alone
    (PnP seeded by ``seed_cam2world``) and its covariance (3, 3) m²; None with fewer than
    :data:`MIN_LANDMARK_POINTS` landmark points."""
    n = len(landmarks)
    if n < MIN_LANDMARK_POINTS:
        return None
    board2cam = invert_transform(seed_cam2world) @ board2world
    rvec = cv2.Rodrigues(board2cam[:3, :3])[0]
    tvec = board2cam[:3, 3].reshape(3, 1).copy()
    rvec, tvec = cv2.solvePnPRefineLM(landmarks.board_points, landmarks.pixels, camera.K, camera.dist, rvec, tvec)
    proj, jac = cv2.projectPoints(landmarks.board_points, rvec, tvec, camera.K, camera.dist)
    res = (proj.reshape(-1, 2) - landmarks.pixels).ravel()
    sigma2 = max(float(res @ res) / max(res.size - 6, 1), REPROJECTION_FLOOR_PX ** 2)
    j = jac[:, :6]  # d pixels / d (rvec, tvec)
    try:
        pose_cov = sigma2 * np.linalg.inv(j.T @ j)
    except np.linalg.LinAlgError:
        return None
    # receiver in the world: B R^T (o - t) + b, o = the receiver's origin in the camera frame
    rot, drot = cv2.Rodrigues(rvec)  # drot (3, 9): d vec(R) (row-major) / d rvec
    b = board2world[:3, :3]
    v = invert_transform(cam2receiver)[:3, 3] - tvec.reshape(3)
    position = b @ (rot.T @ v) + board2world[:3, 3]
    d_rvec = np.stack([b @ (drot[k].reshape(3, 3).T @ v) for k in range(3)], axis=1)
    jp = np.hstack([d_rvec, -b @ rot.T])  # (3, 6)
    return position, jp @ pose_cov @ jp.T


class DistortionFlag:
    """The per-frame test of the module docstring.

    Parameters
    ----------
    model : the correction model whose readings are judged (None: the raw tracker).
    model_name : its variant name (``raw`` for None), for the run's record.
    cam2receiver, board2world : (4, 4).
    camera : the intrinsics the pipeline uses.
    warn : gets one line, once, when the model has no bound (a run without a model judges the
        raw tracker with the fixed tolerance and says so in its ``registration.json`` only).
    """

    def __init__(self, model, model_name: str, cam2receiver: np.ndarray, board2world: np.ndarray, camera,
                 warn=_warn):
        self.model, self.model_name = model, model_name
        self.cam2receiver, self.board2world, self.camera = cam2receiver, board2world, camera
        self.has_bound = model is not None and model.bound is not None
        if model is not None and not self.has_bound:  # a run without a model asked for no correction
            warn(f"distortion flag: model {model_name!r} has no error bound; the flag uses a fixed "
                 f"{NO_BOUND_TRACKER_M * 1000:.0f} mm tracker tolerance (rebuild the model with 'arreg lut build' "
                 "for a per-reading bound)")

    def check(self, reading: FrameReading, landmarks: Landmarks) -> DistortionCheck | None:
        """This frame's test, or None when it cannot be made (no corrected reading, no whole tag)."""
        if reading.status != OK:
            return None
        p, q = reading.position_m, reading.quat_wxyz
        bound = NO_BOUND_TRACKER_M
        if self.model is not None:
            if not self.model.inside_one(p):
                return None
            if self.has_bound:
                p, q, bound, _ = self.model.correct_one_with_bound(p, q)
            else:
                p, q = self.model.correct_one(p, q)
        seed = transform_from_pq(p, q) @ self.cam2receiver
        seen = landmark_receiver(seed, landmarks, self.board2world, self.camera, self.cam2receiver)
        if seen is None:
            return None
        position, cov = seen
        landmark95 = CHI3_95 * math.sqrt(max(float(np.linalg.eigvalsh(cov)[-1]), 0.0))
        disagreement = float(np.linalg.norm(np.asarray(p) - position))
        threshold = float(bound) + landmark95
        return DistortionCheck(disagreement, float(bound), landmark95, threshold, disagreement > threshold,
                               np.asarray(p, float))

    def record(self) -> dict:
        """What ``registration.json`` ``distortion_flag`` says about the test itself."""
        return {"model": self.model_name, "bound": self.has_bound,
                "rule": "disagreement > tracker bound95 + landmark95",
                "fixed_tracker_bound_mm": None if self.has_bound else NO_BOUND_TRACKER_M * 1000,
                "reprojection_floor_px": REPROJECTION_FLOOR_PX}
