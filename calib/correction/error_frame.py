"""Which side of the measured rotation the orientation error sits on.

* ``local`` (the paper's): ``q_measured * q_error = q_true`` — the error is a rotation
  in the receiver's own frame, applied before the measured rotation;
* ``world``: ``q_error * q_measured = q_true`` — the error rotates the transmitter frame.

A position-indexed table can only hold one of them as a function of position; which is
closer to constant over orientations at a point depends on the physics of the error
(field distortion rotates the *sensed* field, i.e. the world side). Measured on held-out
simulated-lab data, ``world`` leaves 1.69° against 2.43° for ``local``, so it is arreg's
default (:data:`arreg.calib.correction.base.DEFAULT_ERROR_FRAME`); the paper's ``local`` stays
available with ``--error-frame local``.
"""
from __future__ import annotations

import numpy as np

from arreg.calib import rotations as rot

ERROR_FRAMES = ("local", "world")


def check_error_frame(frame: str) -> str:
    if frame not in ERROR_FRAMES:
        raise ValueError(f"error frame must be one of {', '.join(ERROR_FRAMES)}, got {frame!r}")
    return frame


def orientation_error(measured_wxyz: np.ndarray, true_wxyz: np.ndarray, frame: str) -> np.ndarray:
    """Error quaternions (..., 4), ``w >= 0``, such that applying them to measured gives true."""
    inv = rot.quat_conjugate(measured_wxyz)
    if check_error_frame(frame) == "local":
        return rot.canonical(rot.quat_multiply(inv, true_wxyz))
    return rot.canonical(rot.quat_multiply(true_wxyz, inv))


def apply_orientation_error(measured_wxyz: np.ndarray, error_wxyz: np.ndarray, frame: str) -> np.ndarray:
    """Corrected receiver2transmitter quaternions (..., 4)."""
    if check_error_frame(frame) == "local":
        return rot.quat_multiply(measured_wxyz, error_wxyz)
    return rot.quat_multiply(error_wxyz, measured_wxyz)
