"""Orientation error quaternions on either side of the measured rotation
(:mod:`arreg.calib.correction.error_frame` says which side and why)."""
from __future__ import annotations

import numpy as np

from arreg.calib import rotations as rot
from arreg.calib.correction.error_frame import check_error_frame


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
