import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.calib import rotations as rot
from arreg.calib.transforms import Pose, invert_transform, pq_from_transform, transform_from_pq, transform_points


def random_pose(rng, src, dst):
    return Pose(rng.normal(size=3), rot.normalize(rng.normal(size=4)), src, dst)


def test_matrix_round_trip(rng):
    p, q = rng.normal(size=(8, 3)), rot.canonical(rot.normalize(rng.normal(size=(8, 4))))
    p2, q2 = pq_from_transform(transform_from_pq(p, q))
    assert_allclose(p2, p)
    assert_allclose(q2, q, atol=1e-12)


def test_invert(rng):
    m = transform_from_pq(rng.normal(size=(5, 3)), rot.normalize(rng.normal(size=(5, 4))))
    assert_allclose(invert_transform(m) @ m, np.broadcast_to(np.eye(4), (5, 4, 4)), atol=1e-12)


def test_pose_composition_order_matches_matrices(rng):
    a2b, b2c = random_pose(rng, "a", "b"), random_pose(rng, "b", "c")
    a2c = b2c @ a2b
    assert (a2c.src, a2c.dst) == ("a", "c")
    assert_allclose(a2c.as_matrix(), b2c.as_matrix() @ a2b.as_matrix(), atol=1e-12)
    pts = rng.normal(size=(4, 3))
    assert_allclose(a2c.apply(pts), b2c.apply(a2b.apply(pts)), atol=1e-12)
    assert_allclose(transform_points(a2c.as_matrix(), pts), a2c.apply(pts), atol=1e-12)


def test_pose_inverse_closes_loop(rng):
    a2b = random_pose(rng, "a", "b")
    loop = a2b.inverse() @ a2b
    assert loop.name == "a2a"
    assert_allclose(loop.position_m, 0, atol=1e-12)
    assert rot.angle_between_deg(loop.quat_wxyz, rot.IDENTITY_WXYZ) < 1e-6


def test_mismatched_frames_refused(rng):
    with pytest.raises(ValueError, match="cannot compose"):
        random_pose(rng, "a", "b") @ random_pose(rng, "c", "d")
