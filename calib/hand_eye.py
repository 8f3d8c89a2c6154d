"""Hand-eye calibration: ``A_i X = X B_i`` and ``A_i X = Y B_i`` on 4×4 stacks.

Thin, convention-checked wrappers around OpenCV (Tsai & Lenz 1989, Park & Martin 1994,
Horaud & Dornaika 1995, Andreff et al. 1999, Daniilidis 1999; Shah 2013, Li et al. 2010)
plus a least-squares refinement of ``A_i X = Y B_i`` over all 12 degrees of freedom.

OpenCV names its frames after a robot. For a head-mounted camera tracked by a magnetic
tracker, with a calibration board fixed in the transmitter's frame:

=================  ==================
OpenCV             arreg
=================  ==================
gripper            tracker receiver
base               tracker transmitter
target / world     board
cam                camera
=================  ==================

so ``calibrate_hand_eye(receiver2transmitter, board2cam)`` returns ``cam2receiver`` and
``solve_ax_yb(board2cam, transmitter2receiver)`` returns ``(transmitter2board, receiver2cam)``.
All transforms are metres and map the first-named frame into the second.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import least_squares

from arreg.calib import rotations as rot
from arreg.calib.transforms import invert_transform, transform_from

AX_XB_METHODS = {
    "tsai": cv2.CALIB_HAND_EYE_TSAI,
    "park": cv2.CALIB_HAND_EYE_PARK,
    "horaud": cv2.CALIB_HAND_EYE_HORAUD,
    "andreff": cv2.CALIB_HAND_EYE_ANDREFF,
    "daniilidis": cv2.CALIB_HAND_EYE_DANIILIDIS,
}
AX_YB_METHODS = {
    "shah": cv2.CALIB_ROBOT_WORLD_HAND_EYE_SHAH,
    "li": cv2.CALIB_ROBOT_WORLD_HAND_EYE_LI,
}
AX_YB_CHOICES = (*AX_YB_METHODS, "lsq", "auto")

# Rotation residuals (rad) are multiplied by this length to be commensurate with
# translation residuals (m): 0.2 m/rad makes 0.5 deg weigh about as much as 1.7 mm,
# the ratio of a magnetic tracker's orientation and position noise.
DEFAULT_ROTATION_SCALE_M = 0.2


@dataclass(frozen=True)
class Residuals:
    """Per-equation disagreement of a hand-eye solution.

    Attributes
    ----------
    rotation_deg : shape (N,), angle of ``(rhs)^-1 lhs`` per equation, degrees.
    translation_m : shape (N,), distance between the translations of lhs and rhs, metres.
    """

    rotation_deg: np.ndarray
    translation_m: np.ndarray

    def summary(self) -> dict:
        """RMS and max of both, as plain floats (for JSON reports)."""
        return {
            "rotation_rms_deg": float(np.sqrt(np.mean(self.rotation_deg ** 2))),
            "rotation_max_deg": float(np.max(self.rotation_deg)),
            "translation_rms_m": float(np.sqrt(np.mean(self.translation_m ** 2))),
            "translation_max_m": float(np.max(self.translation_m)),
        }


def _stack(name: str, m: ArrayLike, min_count: int = 1) -> np.ndarray:
    a = np.asarray(m, dtype=float)
    if a.ndim != 3 or a.shape[1:] != (4, 4):
        raise ValueError(f"{name} must be a stack of 4x4 transforms (N, 4, 4), got shape {a.shape}")
    if len(a) < min_count:
        raise ValueError(f"{name}: need at least {min_count} transforms, got {len(a)}")
    return a


def _pair(A: ArrayLike, B: ArrayLike, min_count: int) -> tuple[np.ndarray, np.ndarray]:
    a, b = _stack("A", A, min_count), _stack("B", B, min_count)
    if len(a) != len(b):
        raise ValueError(f"A and B must have the same length, got {len(a)} and {len(b)}")
    return a, b


def _angle_deg(r: np.ndarray) -> np.ndarray:
    """Rotation angle (degrees) of rotation matrices (..., 3, 3), accurate near zero."""
    return np.degrees(np.linalg.norm(rot.rotvec_from_quat(rot.quat_from_matrix(r)), axis=-1))


def residuals_between(lhs: np.ndarray, rhs: np.ndarray) -> Residuals:
    """Residuals of ``lhs_i == rhs_i`` for two (N, 4, 4) stacks."""
    rel = np.swapaxes(rhs[:, :3, :3], -1, -2) @ lhs[:, :3, :3]
    return Residuals(_angle_deg(rel), np.linalg.norm(lhs[:, :3, 3] - rhs[:, :3, 3], axis=-1))


def _split(m: np.ndarray) -> tuple[list[np.ndarray], list[np.ndarray]]:
    return [x[:3, :3].copy() for x in m], [x[:3, 3].reshape(3, 1).copy() for x in m]


# --- A X = X B ------------------------------------------------------------------------------

def calibrate_hand_eye(gripper2base: ArrayLike, target2cam: ArrayLike, method: str = "park") -> np.ndarray:
    """``cam2gripper`` (4, 4) from stations, exactly as ``cv2.calibrateHandEye``.

    Parameters
    ----------
    gripper2base : shape (N, 4, 4), e.g. ``receiver2transmitter`` per station, metres.
    target2cam : shape (N, 4, 4), e.g. ``board2cam`` from the camera at the same stations.
    method : one of ``tsai, park, horaud, andreff, daniilidis``.

    Needs N >= 3 stations whose relative rotations have non-parallel axes.
    """
    g, t = _pair(gripper2base, target2cam, 3)
    if method not in AX_XB_METHODS:
        raise ValueError(f"unknown hand-eye method {method!r}; choose from {', '.join(AX_XB_METHODS)}")
    rg, tg = _split(g)
    rt, tt = _split(t)
    r, tr = cv2.calibrateHandEye(rg, tg, rt, tt, method=AX_XB_METHODS[method])
    return transform_from(r, tr.reshape(3))


def solve_ax_xb(A: ArrayLike, B: ArrayLike, method: str = "park") -> tuple[np.ndarray, Residuals]:
    """Solve ``A_i X = X B_i`` for X (4, 4), given relative motions A, B of shape (N, 4, 4).

    For the head: ``A_i = receiver2transmitter_0^-1 @ receiver2transmitter_i`` and
    ``B_i = board2cam_0 @ board2cam_i^-1`` give ``X = cam2receiver``.
    Needs N >= 2 motions with non-parallel rotation axes.

    The motions are turned into OpenCV's absolute stations with a virtual station 0 at the
    identity: ``gripper2base = [I, A_i]``, ``target2cam = [I, B_i^-1]``, so that
    ``gripper_0^-1 gripper_i = A_i`` and ``target_0 target_i^-1 = B_i``.
    """
    a, b = _pair(A, B, 2)
    eye = np.eye(4)[None]
    x = calibrate_hand_eye(np.concatenate([eye, a]), np.concatenate([eye, invert_transform(b)]), method)
    return x, residuals_between(a @ x, x @ b)


# --- A X = Y B ------------------------------------------------------------------------------

def _from_params(p: np.ndarray) -> np.ndarray:
    """Two 4x4 transforms from 12 parameters (rotvec, translation) x 2."""
    p = p.reshape(2, 6)
    return transform_from(rot.matrix_from_quat(rot.quat_from_rotvec(p[:, :3])), p[:, 3:])


def _to_params(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    m = np.stack([x, y])
    rv = rot.rotvec_from_quat(rot.quat_from_matrix(m[:, :3, :3]))
    return np.concatenate([rv, m[:, :3, 3]], axis=1).ravel()


def refine_ax_yb(A: ArrayLike, B: ArrayLike, X0: ArrayLike, Y0: ArrayLike,
                 rotation_scale_m: float = DEFAULT_ROTATION_SCALE_M) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares ``(X, Y)`` of ``A_i X = Y B_i`` from a starting guess.

    Minimises, over the 12 parameters (rotation vector and translation of X and Y),
    ``sum_i |t(A_i X) - t(Y B_i)|^2 + (rotation_scale_m * |log((Y B_i)^-1 A_i X)|)^2``.
    """
    a, b = _pair(A, B, 3)

    def fun(p: np.ndarray) -> np.ndarray:
        x, y = _from_params(p)
        lhs, rhs = a @ x, y @ b
        rel = np.swapaxes(rhs[:, :3, :3], -1, -2) @ lhs[:, :3, :3]
        rv = rot.rotvec_from_quat(rot.quat_from_matrix(rel))
        return np.concatenate([(lhs[:, :3, 3] - rhs[:, :3, 3]).ravel(), rotation_scale_m * rv.ravel()])

    sol = least_squares(fun, _to_params(np.asarray(X0, float), np.asarray(Y0, float)), method="lm",
                        x_scale="jac")
    x, y = _from_params(sol.x)
    return x, y


def solve_ax_yb(A: ArrayLike, B: ArrayLike, method: str = "shah",
                rotation_scale_m: float = DEFAULT_ROTATION_SCALE_M) -> tuple[np.ndarray, np.ndarray, Residuals]:
    """Solve ``A_i X = Y B_i`` for X, Y (4, 4) from N >= 3 station pairs (N, 4, 4).

    In OpenCV's robot-world terms ``A_i = world2cam_i`` and ``B_i = base2gripper_i``, giving
    ``X = base2world`` and ``Y = gripper2cam``; for the head ``A_i = board2cam_i``,
    ``B_i = transmitter2receiver_i`` give ``X = transmitter2board``, ``Y = receiver2cam``.

    method : ``shah`` or ``li`` (``cv2.calibrateRobotWorldHandEye``), ``lsq`` (Shah, then
        :func:`refine_ax_yb`), or ``auto`` (the better of Shah and Li by residual, refined).
    """
    a, b = _pair(A, B, 3)
    if method not in AX_YB_CHOICES:
        raise ValueError(f"unknown robot-world method {method!r}; choose from {', '.join(AX_YB_CHOICES)}")
    if method in AX_YB_METHODS:
        ra, ta = _split(a)
        rb, tb = _split(b)
        rx, tx, ry, ty = cv2.calibrateRobotWorldHandEye(ra, ta, rb, tb, method=AX_YB_METHODS[method])
        x, y = transform_from(rx, tx.reshape(3)), transform_from(ry, ty.reshape(3))
    else:
        starts = ["shah"] if method == "lsq" else list(AX_YB_METHODS)
        best = None
        for start in starts:
            x0, y0, res = solve_ax_yb(a, b, start)
            cost = np.sum(res.translation_m ** 2) + np.sum((rotation_scale_m * np.radians(res.rotation_deg)) ** 2)
            if best is None or cost < best[0]:
                best = (cost, x0, y0)
        x, y = refine_ax_yb(a, b, best[1], best[2], rotation_scale_m)
    return x, y, residuals_between(a @ x, y @ b)
