import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.calib import rotations as rot
from arreg.calib.averaging import average_positions, average_quaternions, average_quaternions_scipy
from arreg.calib.metrics import orientation_error_deg, orientation_noise, position_error_m, position_noise_m


def test_svd_average_agrees_with_scipy_mean(rng):
    centre = rot.normalize(rng.normal(size=4))
    for spread in (0.01, 0.3, 1.0):
        noise = rot.quat_from_rotvec(rng.normal(scale=spread, size=(11, 3)))
        qs = rot.quat_multiply(centre, noise)
        qs[::2] *= -1  # sign flips must not matter
        assert rot.angle_between_deg(average_quaternions(qs), average_quaternions_scipy(qs)) < 1e-6
        w = rng.uniform(0.1, 1.0, 11)
        assert rot.angle_between_deg(average_quaternions(qs, w), average_quaternions_scipy(qs, w)) < 1e-6


def test_average_of_symmetric_pair_is_midpoint():
    a = rot.quat_from_rotvec([0, 0, 0.2])
    b = rot.quat_from_rotvec([0, 0, -0.2])
    assert rot.angle_between_deg(average_quaternions(np.stack([a, b])), rot.IDENTITY_WXYZ) < 1e-9


def test_batched_average_over_groups(rng):
    qs = rot.normalize(rng.normal(size=(4, 7, 4)))
    batched = average_quaternions(qs)
    for g in range(4):
        assert rot.angle_between_deg(batched[g], average_quaternions(qs[g])) < 1e-9


def test_weighted_positions():
    p = np.array([[0, 0, 0], [2, 0, 0.0]])
    assert_allclose(average_positions(p, np.array([1.0, 3.0])), [1.5, 0, 0])


def test_error_metrics():
    assert position_error_m([0, 0, 0], [0.003, 0.004, 0]) == pytest.approx(0.005)
    q = rot.quat_from_rotvec([0, np.radians(3.0), 0])
    assert orientation_error_deg(rot.IDENTITY_WXYZ, q) == pytest.approx(3.0)


def test_noise_metrics_are_bounding_box_diagonals():
    pos = np.array([[0, 0, 0], [0.01, 0.0, 0.0], [0.0, 0.02, 0.0]])
    assert position_noise_m(pos) == pytest.approx(np.hypot(0.01, 0.02))
    # rotations about z move the x-axis tip in the xy plane; 2.9° ≈ the paper's 0.05 cut-off
    qs = rot.quat_from_rotvec(np.array([[0, 0, 0], [0, 0, np.radians(2.9)]]))
    assert orientation_noise(qs) == pytest.approx(0.0506, abs=2e-4)


def test_orientation_bias_is_the_mean_error_not_its_spread(rng):
    from arreg.calib.metrics import orientation_bias_deg
    truth = rot.normalize(rng.normal(size=(400, 4)))
    bias = rot.quat_from_rotvec([0, 0, np.radians(0.5)])
    jitter = rot.quat_from_rotvec(rng.normal(scale=np.radians(0.5), size=(400, 3)))
    measured = rot.quat_multiply(truth, rot.quat_multiply(bias, jitter))  # receiver-frame error
    assert orientation_bias_deg(truth, measured) == pytest.approx(0.5, abs=0.05)
    assert orientation_bias_deg(truth, truth) == pytest.approx(0.0, abs=1e-9)
