"""Head-to-camera calibration: ``cam2receiver`` of a camera rigid on a tracker receiver.

Data: at each station i the tracker reports ``receiver2transmitter_i`` (T_i) and the camera
sees a board fixed in the transmitter frame (pixels of known board points). Unknowns:
``cam2receiver`` (X) and ``board2transmitter`` (Z), related by

.. math:: Z = T_i \\, X \\, C_i, \\qquad C_i = \\mathrm{board2cam}_i.

1. Closed forms: every ``cv2.calibrateHandEye`` method on (T_i, C_i) and
   ``cv2.calibrateRobotWorldHandEye`` (Shah, Li) on (C_i, T_i^-1) (:mod:`arreg.calib.hand_eye`).
2. Refinement by the board's reprojection error (Bajura & Neumann's iterative fit, made a
   maximum-likelihood problem): ``joint`` estimates X, Z and a small correction of every
   tracker pose, each weighted by its noise (pixels, tracker rotation, tracker position),
   seeded by ``pose``, the same fit in pose space with the camera poses taken as exact;
   ``reprojection`` trusts the tracker poses as given (the classic formulation).

The camera pins C_i to ~0.1 deg / ~0.2 mm, the tracker's orientation is its weakest
output (degrees), its position much better after a LUT. Positions alone determine Z and
the receiver's origin in the camera frame; the receiver's *axes* are seen by nothing but
the tracker, so the rotation of X is the station average of the tracker's orientation:
its random part averages out, its mean (receiver-frame bias) goes into X whole. That
bias is the floor of any hand-eye method; ``arreg calibrate head-camera --simulate``
prints it.
All lengths metres, angles radians unless a name says ``_deg``; pixels are OpenCV's.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import least_squares

from arreg.calib import rotations as rot
from arreg.calib.averaging import average_positions, average_rotation_matrices
from arreg.calib.hand_eye import AX_XB_METHODS, AX_YB_METHODS, calibrate_hand_eye, solve_ax_yb
from arreg.calib.transforms import invert_transform, transform_from

REFINEMENTS = ("joint", "pose", "reprojection", "none")


@dataclass(frozen=True)
class Station:
    """One station: the tracker's receiver pose and the board as the camera saw it.

    Parameters
    ----------
    receiver2transmitter : (4, 4), as reported (or LUT-corrected), metres.
    object_points : (M, 3) board points seen, board frame, metres.
    image_points : (M, 2) their pixels.
    """

    receiver2transmitter: np.ndarray
    object_points: np.ndarray
    image_points: np.ndarray


@dataclass(frozen=True)
class NoiseModel:
    """Standard deviations weighting the refinement: pixels, tracker rotation (deg), position (m)."""

    pixel_px: float = 0.3
    tracker_rotation_deg: float = 1.0
    tracker_position_m: float = 0.003


@dataclass
class HeadCameraSolution:
    """``cam2receiver`` and ``board2transmitter`` (4, 4) with how they were found."""

    cam2receiver: np.ndarray
    board2transmitter: np.ndarray
    method: str
    refinement: str
    reprojection_rms_px: float
    closed_forms: dict = field(default_factory=dict)  # method -> {"cam2receiver", "rms_px"}
    tracker_corrections: np.ndarray | None = None  # (N, 6) rotvec (rad), translation (m), joint only


def _rt(m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return cv2.Rodrigues(np.ascontiguousarray(m[:3, :3]))[0], np.ascontiguousarray(m[:3, 3])


def project_board(board2cam: np.ndarray, object_points: np.ndarray, K: np.ndarray, dist: np.ndarray) -> np.ndarray:
    """Pixels (M, 2) of board points seen from ``board2cam`` (4, 4)."""
    rvec, tvec = _rt(board2cam)
    uv, _ = cv2.projectPoints(np.asarray(object_points, float), rvec, tvec, K, dist)
    return uv.reshape(-1, 2)


def board2cam_pnp(station: Station, K: np.ndarray, dist: np.ndarray) -> np.ndarray:
    """The camera's own estimate of ``board2cam`` at a station (SQPnP then LM)."""
    obj, img = np.asarray(station.object_points, float), np.asarray(station.image_points, float)
    _, rvec, tvec = cv2.solvePnP(obj, img, K, dist, flags=cv2.SOLVEPNP_SQPNP)
    rvec, tvec = cv2.solvePnPRefineLM(obj, img, K, dist, rvec, tvec)
    return transform_from(cv2.Rodrigues(rvec)[0], tvec.reshape(3))


def predicted_board2cam(receiver2transmitter: np.ndarray, cam2receiver: np.ndarray,
                        board2transmitter: np.ndarray) -> np.ndarray:
    """``board2cam = (T X)^-1 Z`` for one or many stations (..., 4, 4)."""
    return invert_transform(receiver2transmitter @ cam2receiver) @ board2transmitter


def board_from_stations(receiver2transmitter: np.ndarray, cam2receiver: np.ndarray,
                        board2cam: np.ndarray) -> np.ndarray:
    """Per-station ``board2transmitter = T_i X C_i`` (N, 4, 4); constant if all is right."""
    return receiver2transmitter @ cam2receiver @ board2cam


def mean_transform(m: np.ndarray) -> np.ndarray:
    """Chordal mean rotation and mean translation of (N, 4, 4)."""
    return transform_from(average_rotation_matrices(m[:, :3, :3]), average_positions(m[:, :3, 3]))


def _reprojection_rms(stations, board2cam, K, dist) -> float:
    sq = [np.sum((project_board(c, s.object_points, K, dist) - s.image_points) ** 2, axis=1)
          for s, c in zip(stations, board2cam)]
    return float(np.sqrt(np.mean(np.concatenate(sq))))


def closed_form_solutions(T: np.ndarray, C: np.ndarray) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """``{method: (cam2receiver, board2transmitter)}`` for every OpenCV method."""
    out = {}
    for name in AX_XB_METHODS:
        x = calibrate_hand_eye(T, C, name)
        out[name] = (x, mean_transform(board_from_stations(T, x, C)))
    for name in AX_YB_METHODS:
        transmitter2board, receiver2cam, _ = solve_ax_yb(C, invert_transform(T), name)
        out[name] = (invert_transform(receiver2cam), invert_transform(transmitter2board))
    return out


def _pose(p: np.ndarray) -> np.ndarray:
    return transform_from(rot.matrix_from_quat(rot.quat_from_rotvec(p[..., :3])), p[..., 3:])


def _params(m: np.ndarray) -> np.ndarray:
    return np.concatenate([rot.rotvec_from_quat(rot.quat_from_matrix(m[:3, :3])), m[:3, 3]])


def refine_pose_space(T: np.ndarray, C: np.ndarray, cam2receiver0: np.ndarray, board2transmitter0: np.ndarray,
                      noise: NoiseModel = NoiseModel()) -> tuple[np.ndarray, np.ndarray]:
    """``(X, Z)`` minimising the tracker's disagreement with the camera, in the tracker's terms.

    Each station predicts the receiver pose ``T_i* = Z C_i^-1 X^-1``; the residual is its
    rotation (transmitter frame) over ``noise.tracker_rotation_deg`` and its position over
    ``noise.tracker_position_m``. Comparing receiver poses, not ``transmitter2cam``, keeps the
    transmitter's metre-long lever arm from turning rotation noise into translation residuals.
    """
    cam2board = invert_transform(C)
    rot_sigma = np.radians(noise.tracker_rotation_deg)
    rt = np.swapaxes(T[:, :3, :3], -1, -2)

    def fun(p: np.ndarray) -> np.ndarray:
        x, z = _pose(p[:6]), _pose(p[6:])
        t_star = z @ cam2board @ invert_transform(x)
        d_rot = rot.rotvec_from_quat(rot.quat_from_matrix(t_star[:, :3, :3] @ rt))
        return np.concatenate([(d_rot / rot_sigma).ravel(),
                               ((t_star[:, :3, 3] - T[:, :3, 3]) / noise.tracker_position_m).ravel()])

    sol = least_squares(fun, np.concatenate([_params(cam2receiver0), _params(board2transmitter0)]), method="lm")
    return _pose(sol.x[:6]), _pose(sol.x[6:])


def refine(stations: list[Station], K: ArrayLike, dist: ArrayLike, cam2receiver0: np.ndarray,
           board2transmitter0: np.ndarray, noise: NoiseModel = NoiseModel(),
           joint: bool = True) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Minimise the board's reprojection error over all stations.

    ``joint``: also estimate a correction ``(rotvec, translation)`` of each tracker pose,
    applied in the transmitter frame (``T_i' = exp(w_i) R_i, p_i + d_i``), penalised by
    ``noise.tracker_*``. Returns ``(cam2receiver, board2transmitter, corrections (N, 6) or None)``.
    """
    K, dist = np.asarray(K, float), np.asarray(dist, float)
    T = np.array([s.receiver2transmitter for s in stations])
    n = len(stations)
    rot_sigma = np.radians(noise.tracker_rotation_deg)

    def tracker(p_corr: np.ndarray) -> np.ndarray:
        if not joint:
            return T
        corr = _pose(p_corr.reshape(n, 6))
        out = T.copy()
        out[:, :3, :3] = corr[:, :3, :3] @ T[:, :3, :3]
        out[:, :3, 3] += corr[:, :3, 3]
        return out

    def fun(p: np.ndarray) -> np.ndarray:
        x, z = _pose(p[:6]), _pose(p[6:12])
        c = predicted_board2cam(tracker(p[12:]), x, z)
        res = [((project_board(ci, s.object_points, K, dist) - s.image_points) / noise.pixel_px).ravel()
               for s, ci in zip(stations, c)]
        if joint:
            corr = p[12:].reshape(n, 6)
            res.append((corr[:, :3] / rot_sigma).ravel())
            res.append((corr[:, 3:] / noise.tracker_position_m).ravel())
        return np.concatenate(res)

    corr0 = np.zeros((n if joint else 0, 6))
    if joint:
        # Start each tracker correction where it makes the board reproject exactly under
        # (X0, Z0): T_i* = Z0 C_i^-1 X0^-1 with C_i from PnP. Only the priors then pull.
        c = np.array([board2cam_pnp(s, K, dist) for s in stations])
        t_star = board2transmitter0 @ invert_transform(c) @ invert_transform(cam2receiver0)
        d_rot = t_star[:, :3, :3] @ np.swapaxes(T[:, :3, :3], -1, -2)
        corr0[:, :3] = rot.rotvec_from_quat(rot.quat_from_matrix(d_rot))
        corr0[:, 3:] = t_star[:, :3, 3] - T[:, :3, 3]
    p0 = np.concatenate([_params(cam2receiver0), _params(board2transmitter0), corr0.ravel()])
    # Dense Levenberg-Marquardt: 12 + 6N parameters converge in ~10 Jacobians; trf with a
    # sparse Jacobian needed hundreds of evaluations here.
    sol = least_squares(fun, p0, method="lm", x_scale="jac", xtol=1e-8, ftol=1e-8)
    corr = sol.x[12:].reshape(n, 6) if joint else None
    return _pose(sol.x[:6]), _pose(sol.x[6:12]), corr


def solve_head_camera(stations: list[Station], K: ArrayLike, dist: ArrayLike, refinement: str = "joint",
                      noise: NoiseModel = NoiseModel(), board2cam: np.ndarray | None = None) -> HeadCameraSolution:
    """All closed forms, then the refinement from the best of them (lowest reprojection RMS).

    Parameters
    ----------
    stations : >= 3 stations.
    K, dist : camera intrinsics (OpenCV).
    refinement : ``joint`` (bundle adjustment with per-station tracker corrections),
        ``pose`` (its pose-space approximation: camera poses taken as exact, fast),
        ``reprojection`` (tracker poses taken as exact) or ``none`` (best closed form).
    board2cam : (N, 4, 4) per-station camera poses if already known; else PnP per station.
    """
    if refinement not in REFINEMENTS:
        raise ValueError(f"unknown refinement {refinement!r}; choose from {', '.join(REFINEMENTS)}")
    if len(stations) < 3:
        raise ValueError(f"head-to-camera calibration needs at least 3 stations, got {len(stations)}")
    K, dist = np.asarray(K, float), np.asarray(dist, float)
    T = np.array([s.receiver2transmitter for s in stations])
    C = np.array([board2cam_pnp(s, K, dist) for s in stations]) if board2cam is None else np.asarray(board2cam)
    closed = {}
    for name, (x, z) in closed_form_solutions(T, C).items():
        closed[name] = {"cam2receiver": x, "board2transmitter": z,
                        "rms_px": _reprojection_rms(stations, predicted_board2cam(T, x, z), K, dist)}
    best = min(closed, key=lambda k: closed[k]["rms_px"] if np.isfinite(closed[k]["rms_px"]) else np.inf)
    x, z = closed[best]["cam2receiver"], closed[best]["board2transmitter"]
    corr = None
    if refinement in ("joint", "pose"):
        # The pose-space optimum (camera poses taken as exact) is the same minimum when pixels
        # are precise, and close enough that the full problem converges in a few steps.
        x, z = refine_pose_space(T, C, x, z, noise)
    if refinement in ("joint", "reprojection"):
        x, z, corr = refine(stations, K, dist, x, z, noise, joint=refinement == "joint")
    return HeadCameraSolution(x, z, best, refinement,
                              _reprojection_rms(stations, predicted_board2cam(T, x, z), K, dist), closed, corr)
