"""Error and noise metrics exactly as the paper's §3.2.

* position error: distance between the two frames' origins;
* orientation error: angle of the rotation taking one frame to the other;
* position noise: diagonal of the bounding box of a sample's readings;
* orientation noise: diagonal of the bounding box of the tips of a unit vector
  rotated by each reading's quaternion (a chord length on the unit sphere; the paper's
  0.05 cut-off is about 2.9°). The unit vector is the receiver's x axis, the FOB's
  boresight; the paper does not say which it used.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from arreg.calib import rotations as rot
from arreg.calib.averaging import average_rotation_matrices

NOISE_UNIT_VECTOR = np.array([1.0, 0.0, 0.0])


def position_error_m(p_a: ArrayLike, p_b: ArrayLike) -> np.ndarray:
    """Euclidean distance (m) between positions (..., 3)."""
    return np.linalg.norm(np.asarray(p_a, float) - np.asarray(p_b, float), axis=-1)


def orientation_error_deg(q_a: ArrayLike, q_b: ArrayLike) -> np.ndarray:
    """Angle (degrees) of the rotation between orientations (..., 4)."""
    return rot.angle_between_deg(q_a, q_b)


def bounding_box_diagonal(points: ArrayLike) -> np.ndarray:
    """Diagonal length of the axis-aligned box around (..., N, 3) points."""
    p = np.asarray(points, dtype=float)
    return np.linalg.norm(p.max(axis=-2) - p.min(axis=-2), axis=-1)


def position_noise_m(positions_m: ArrayLike) -> np.ndarray:
    """Noise metric (m) of one sample's readings, (..., N, 3) -> (...)."""
    return bounding_box_diagonal(positions_m)


def orientation_noise(quats_wxyz: ArrayLike) -> np.ndarray:
    """Noise metric (unit-vector lengths) of one sample's readings, (..., N, 4) -> (...)."""
    tips = rot.rotate(quats_wxyz, NOISE_UNIT_VECTOR)
    return bounding_box_diagonal(tips)


def orientation_bias_deg(true_wxyz: ArrayLike, measured_wxyz: ArrayLike) -> float:
    """Angle (degrees) of the mean receiver-frame orientation error over (N, 4) poses.

    Nothing but the tracker sees the receiver's axes, so this part of its error goes into a
    head-to-camera calibration whole: it is the floor of the rotation error any hand-eye
    method reaches.
    """
    err = np.swapaxes(rot.matrix_from_quat(true_wxyz), -1, -2) @ rot.matrix_from_quat(measured_wxyz)
    mean = rot.quat_from_matrix(average_rotation_matrices(err))
    return float(np.degrees(np.linalg.norm(rot.rotvec_from_quat(mean))))
