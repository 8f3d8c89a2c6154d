import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.calib import rotations as rot
from arreg.calib.point_registration import register_points, square_corners
from arreg.calib.transforms import transform_from_pq, transform_points


def _random_a2b(rng):
    return transform_from_pq(rng.uniform(-1, 1, 3), rot.normalize(rng.normal(size=4)))


def test_recovers_exact_rigid_transform(rng):
    a2b = _random_a2b(rng)
    a = rng.uniform(-0.5, 0.5, (10, 3))
    reg = register_points(a, transform_points(a2b, a))
    assert_allclose(reg.a2b, a2b, atol=1e-12)
    assert reg.scale == 1.0
    assert reg.rms_m < 1e-12


def test_square_touch_with_noise_reports_residual_rms(rng):
    frame2base = _random_a2b(rng)
    corners = square_corners(0.6)
    noise = rng.normal(scale=0.0005, size=(4, 3))
    reg = register_points(corners, transform_points(frame2base, corners) + noise)
    # The residual RMS is what a user sees; it must match the spread actually left over.
    expected = np.sqrt(np.mean(np.sum((transform_points(reg.a2b, corners) - transform_points(frame2base, corners)
                                       - noise) ** 2, axis=1)))
    assert_allclose(reg.rms_m, expected, rtol=1e-9)
    assert 0 < reg.rms_m < 0.001
    assert np.linalg.norm(reg.a2b[:3, 3] - frame2base[:3, 3]) < 0.002


def test_umeyama_scale_and_reflection_guard(rng):
    a2b = _random_a2b(rng)
    a = rng.uniform(-1, 1, (20, 3))
    b = 2.5 * (a @ a2b[:3, :3].T) + a2b[:3, 3]
    reg = register_points(a, b, with_scale=True)
    assert_allclose(reg.scale, 2.5, rtol=1e-12)
    assert_allclose(reg.a2b[:3, :3], a2b[:3, :3], atol=1e-12)
    # A mirrored copy cannot be matched by a rotation: the fit stays a proper rotation.
    mirrored = register_points(a, a * np.array([1, 1, -1]))
    assert_allclose(np.linalg.det(mirrored.a2b[:3, :3]), 1.0)
    assert mirrored.rms_m > 0.1


def test_weights_ignore_an_outlier(rng):
    a2b = _random_a2b(rng)
    a = rng.uniform(-1, 1, (8, 3))
    b = transform_points(a2b, a)
    b[0] += 0.5
    w = np.ones(8)
    w[0] = 0.0
    assert_allclose(register_points(a, b, weights=w).a2b, a2b, atol=1e-10)


@pytest.mark.parametrize("a, b, match", [
    (np.zeros((2, 3)), np.zeros((2, 3)), "at least 3"),
    (np.zeros((4, 3)), np.zeros((5, 3)), r"\(N, 3\)"),
    (np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0.0]]), np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0.0]]), "collinear"),
    (np.array([[0, 0, 0], [1, 0, 0], [np.nan, 1, 0]]), np.eye(3), "NaN"),
])
def test_rejects_bad_input(a, b, match):
    with pytest.raises(ValueError, match=match):
        register_points(a, b)
