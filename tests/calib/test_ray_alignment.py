import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.calib import rotations as rot
from arreg.calib.ray_alignment import correct_orientation, smallest_rotation, unit, wahba_rotation


def scene(rng, n):
    r_true = rot.matrix_from_quat(rot.normalize(rng.normal(size=4)))
    c = rng.normal(size=3)
    x = c + r_true @ np.array([0, 0, 0.5]) + rng.normal(scale=0.15, size=(n, 3))
    rays = unit((x - c) @ r_true)  # R^T (x - c) in camera coordinates
    return r_true, c, x, rays


def angle_deg(r_a, r_b):
    return float(rot.angle_between_deg(rot.quat_from_matrix(r_a), rot.quat_from_matrix(r_b)))


def test_smallest_rotation_maps_and_is_minimal(rng):
    a, b = unit(rng.normal(size=3)), unit(rng.normal(size=3))
    r = smallest_rotation(a, b)
    assert_allclose(r @ a, b, atol=1e-12)
    assert angle_deg(r, np.eye(3)) == pytest.approx(np.degrees(np.arccos(a @ b)))
    assert_allclose(smallest_rotation(a, -a) @ a, -a, atol=1e-12)
    assert_allclose(smallest_rotation(a, a), np.eye(3), atol=1e-12)


def test_wahba_exact_with_two_or_more_rays(rng):
    for n in (2, 3, 10):
        r_true, c, x, rays = scene(rng, n)
        assert angle_deg(wahba_rotation(rays, x - c), r_true) < 1e-8


def test_correct_orientation_by_landmark_count(rng):
    r_true, c, x, rays = scene(rng, 4)
    r_tracker = rot.matrix_from_quat(rot.quat_from_rotvec(np.radians([2.0, -1.0, 1.5]))) @ r_true
    assert_allclose(correct_orientation(c, r_tracker, rays[:0], x[:0]), r_tracker)
    one = correct_orientation(c, r_tracker, rays[:1], x[:1])
    assert_allclose(one @ rays[0], unit(x[0] - c), atol=1e-12)  # the ray now meets its landmark
    assert angle_deg(one, r_true) < angle_deg(r_tracker, r_true)
    assert angle_deg(correct_orientation(c, r_tracker, rays, x), r_true) < 1e-8


def test_mismatched_counts_rejected():
    with pytest.raises(ValueError, match="2 rays but 1 landmarks"):
        correct_orientation(np.zeros(3), np.eye(3), np.ones((2, 3)), np.ones((1, 3)))
