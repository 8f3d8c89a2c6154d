"""Synthetic calibration data (tests, docs, benchmarks): a smooth analytic distortion.

Measured position = true + a smooth field (a few cm); measured rotation = a smooth
position-dependent rotation (a few degrees) applied on the chosen side of the true one;
plus reading noise. Returned as a SampleSet (as if averaged from readings).
"""
from __future__ import annotations

import numpy as np

from arreg.calib import rotations as rot
from arreg.calib.samples import SampleSet


def position_distortion_m(p: np.ndarray) -> np.ndarray:
    """(N, 3) -> (N, 3): measured - true, up to ~4 cm, smooth."""
    x, y, z = p[:, 0], p[:, 1], p[:, 2]
    return 0.03 * np.stack([np.sin(1.3 * x + 0.4 * z), np.cos(1.1 * y) * 0.8 * x, 0.5 * np.sin(0.9 * (x + y + z))],
                           axis=1) + 0.01 * p * np.linalg.norm(p, axis=1, keepdims=True)


# localised distortions (a metal object's bumps, ~0.2 m wide) that a low-degree polynomial cannot
# follow and a 5 cm table fed sparse samples smooths away: the set where an RBF wins (--method auto)
BUMP_CENTRES_M = np.array([[0.3, 0.2, -0.1], [-0.35, 0.1, 0.3], [0.0, -0.4, 0.0], [0.1, 0.3, 0.45]])
BUMP_AMPLITUDES_M = 3 * np.array([[0.03, -0.01, 0.02], [-0.02, 0.03, 0.01], [0.01, 0.02, -0.03], [-0.02, -0.02, 0.02]])
BUMP_WIDTH_M = 0.2


def bump_distortion_m(p: np.ndarray) -> np.ndarray:
    """(N, 3) -> (N, 3): measured - true, four Gaussian bumps of up to ~11 cm."""
    d2 = ((p[:, None, :] - BUMP_CENTRES_M[None]) ** 2).sum(axis=-1)
    return np.exp(-d2 / (2 * BUMP_WIDTH_M ** 2)) @ BUMP_AMPLITUDES_M


def rotation_distortion_rotvec(p: np.ndarray) -> np.ndarray:
    """(N, 3) -> (N, 3) rotation vectors (rad), a few degrees, smooth in position."""
    x, y, z = p[:, 0], p[:, 1], p[:, 2]
    return np.radians(3.0) * np.stack([np.sin(x + 0.5 * y), np.cos(0.7 * z) * y, 0.6 * np.sin(1.2 * x * y + z)], axis=1)


def make_samples(n: int, seed: int, frame: str = "world", noise_pos_m: float = 0.001,
                 noise_deg: float = 0.1, radius_m: float = 0.8, position_distortion=position_distortion_m) -> SampleSet:
    """``n`` samples scattered in a ball of ``radius_m``; orientation error on ``frame``'s side;
    ``position_distortion`` maps true positions (N, 3) to measured - true (N, 3), m."""
    rng = np.random.default_rng(seed)
    true_p = rng.uniform(-1, 1, (4 * n, 3))
    true_p = true_p[np.linalg.norm(true_p, axis=1) <= 1][:n] * radius_m
    true_q = rot.canonical(rot.normalize(rng.normal(size=(n, 4))))  # uniform on SO(3)
    meas_p = true_p + position_distortion(true_p) + rng.normal(0, noise_pos_m, (n, 3))
    err = rot.quat_from_rotvec(rotation_distortion_rotvec(meas_p))
    noise = rot.quat_from_rotvec(rng.normal(0, np.radians(noise_deg), (n, 3)))
    # true = err * meas (world) or meas * err (local)  =>  meas = err^-1 * true or true * err^-1
    inv = rot.quat_conjugate(err)
    meas_q = rot.quat_multiply(inv, true_q) if frame == "world" else rot.quat_multiply(true_q, inv)
    meas_q = rot.canonical(rot.quat_multiply(noise, meas_q))
    z = np.zeros(n)
    return SampleSet(np.arange(n), meas_p, meas_q, true_p, true_q, z + 0.002, z + 0.005, z + 0.001, z + 0.002,
                     z + 11, z + 3)
