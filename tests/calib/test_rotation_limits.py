"""The README's limits, hemisphere flips of the quaternion: q and -q are one rotation, so rotation
averaging, slerp and the error / noise metrics give the same answer for either sign (random data,
random signs)."""
from __future__ import annotations

import numpy as np
from numpy.testing import assert_allclose

from arreg.calib import rotations as rot
from arreg.calib.averaging import average_quaternions
from arreg.calib.metrics import orientation_error_deg, orientation_noise


def _flips(rng, shape):
    return np.where(rng.random(shape + (1,)) < 0.5, -1.0, 1.0)


def _near(rng, n, centre, spread_rad):
    turn = rot.quat_from_rotvec(rng.normal(scale=spread_rad, size=(n, 3)))
    return rot.quat_multiply(turn, np.broadcast_to(centre, (n, 4)))


def test_averaging_is_sign_invariant():
    rng = np.random.default_rng(21)
    for _ in range(20):
        q = _near(rng, 11, rot.normalize(rng.normal(size=4)), 0.05)
        w = rng.uniform(0.1, 1.0, 11)
        a = average_quaternions(q, w)
        b = average_quaternions(q * _flips(rng, (11,)), w)
        assert rot.angle_between_deg(a, b) < 1e-9


def test_slerp_is_sign_invariant():
    rng = np.random.default_rng(22)
    q0 = rot.normalize(rng.normal(size=(500, 4)))
    q1 = _near(rng, 500, np.array([1.0, 0, 0, 0]), 0.8)
    q1 = rot.quat_multiply(q1, q0)
    t = rng.uniform(0, 1, (500, 1))
    a = rot.quat_slerp(q0, q1, t)
    b = rot.quat_slerp(q0 * _flips(rng, (500,)), q1 * _flips(rng, (500,)), t)
    assert_allclose(rot.angle_between_deg(a, b), 0.0, atol=1e-6)
    # and the interpolated angle is along the shorter arc: never more than the end points' gap
    gap = rot.angle_between_deg(q0, q1)
    assert np.all(rot.angle_between_deg(q0, b) <= gap + 1e-6)


def test_error_metric_is_sign_invariant():
    rng = np.random.default_rng(23)
    q = rot.normalize(rng.normal(size=(400, 4)))
    r = _near(rng, 400, np.array([1.0, 0, 0, 0]), 0.3)
    r = rot.quat_multiply(r, q)
    a = orientation_error_deg(q, r)
    b = orientation_error_deg(q * _flips(rng, (400,)), r * _flips(rng, (400,)))
    assert_allclose(a, b, atol=1e-9)
    assert_allclose(orientation_error_deg(q, -q), 0.0, atol=1e-6)
    assert np.all(a <= 180.0)


def test_noise_metric_is_sign_invariant():
    rng = np.random.default_rng(24)
    readings = np.stack([_near(rng, 11, rot.normalize(rng.normal(size=4)), 0.01) for _ in range(30)])
    a = orientation_noise(readings)
    b = orientation_noise(readings * _flips(rng, (30, 11)))
    assert_allclose(a, b, atol=1e-9)


def test_rotations_normalise_where_they_rotate():
    """Readers accept a quaternion within 1e-3 of unit norm as written; the functions that turn it into
    a rotation (matrix, rotate, rotation vector, slerp, angle) normalise it, so its scale never leaks."""
    from arreg.calib.readings_csv import QUAT_NORM_TOLERANCE

    rng = np.random.default_rng(25)
    q = rot.normalize(rng.normal(size=(300, 4)))
    s = q * (1.0 + rng.uniform(-1, 1, (300, 1)) * QUAT_NORM_TOLERANCE)
    m = rot.matrix_from_quat(s)
    assert_allclose(m @ np.swapaxes(m, -1, -2), np.broadcast_to(np.eye(3), m.shape), atol=1e-12)
    v = rng.normal(size=(300, 3))
    assert_allclose(rot.rotate(s, v), rot.rotate(q, v), atol=1e-12)
    assert_allclose(rot.rotvec_from_quat(s), rot.rotvec_from_quat(q), atol=1e-9)
    assert_allclose(rot.angle_between_deg(s, q), 0.0, atol=1e-5)
    assert_allclose(np.linalg.norm(rot.quat_slerp(s, s[::-1], 0.3), axis=-1), 1.0, atol=1e-12)
