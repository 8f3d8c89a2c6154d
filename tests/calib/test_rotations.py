import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.spatial.transform import Rotation

from arreg.calib import rotations as rot


def random_quats(rng, n):
    return rot.normalize(rng.normal(size=(n, 4)))


def test_scipy_boundary_is_scalar_first(rng):
    q = random_quats(rng, 20)
    assert_allclose(rot.rotation_from_quat(q).as_quat(), np.roll(q, -1, axis=1))
    assert_allclose(rot.quat_from_rotation(rot.rotation_from_quat(q)), rot.canonical(q), atol=1e-12)


def test_matrix_round_trip_and_matches_scipy(rng):
    q = rot.canonical(random_quats(rng, 50))
    m = rot.matrix_from_quat(q)
    assert_allclose(m, rot.rotation_from_quat(q).as_matrix(), atol=1e-12)
    assert_allclose(rot.quat_from_matrix(m), q, atol=1e-12)


def test_multiply_order_matches_matrix_order(rng):
    q_a2b, q_b2c = random_quats(rng, 10), random_quats(rng, 10)
    q_a2c = rot.quat_multiply(q_b2c, q_a2b)
    assert_allclose(rot.matrix_from_quat(q_a2c), rot.matrix_from_quat(q_b2c) @ rot.matrix_from_quat(q_a2b), atol=1e-12)


def test_conjugate_inverts(rng):
    q = random_quats(rng, 10)
    ident = rot.quat_multiply(q, rot.quat_conjugate(q))
    assert_allclose(rot.canonical(ident), np.tile(rot.IDENTITY_WXYZ, (10, 1)), atol=1e-12)


def test_slerp_end_points_and_midpoint(rng):
    q0, q1 = random_quats(rng, 5), random_quats(rng, 5)
    assert_allclose(rot.angle_between_deg(rot.quat_slerp(q0, q1, 0.0), q0), 0, atol=1e-6)
    assert_allclose(rot.angle_between_deg(rot.quat_slerp(q0, q1, 1.0), q1), 0, atol=1e-6)
    mid = rot.quat_slerp(q0, q1, 0.5)
    assert_allclose(rot.angle_between_deg(q0, mid), rot.angle_between_deg(mid, q1), atol=1e-9)
    assert_allclose(2 * rot.angle_between_deg(q0, mid), rot.angle_between_deg(q0, q1), atol=1e-9)


def test_slerp_takes_short_arc():
    q0 = rot.IDENTITY_WXYZ
    q1 = -rot.quat_from_rotvec([0, 0, np.radians(10)])
    assert rot.angle_between_deg(rot.quat_slerp(q0, q1, 0.5), q0) == pytest.approx(5.0)


def test_angle_between_small_and_sign_invariant():
    q = rot.quat_from_rotvec([1e-7, 0, 0])
    assert rot.angle_between_rad(rot.IDENTITY_WXYZ, q) == pytest.approx(1e-7, rel=1e-6)
    assert rot.angle_between_deg(q, -q) == pytest.approx(0.0, abs=1e-9)


def test_rotvec_round_trip(rng):
    v = rng.normal(size=(20, 3))
    v *= (np.pi * 0.99 / np.linalg.norm(v, axis=1) * rng.uniform(0, 1, 20))[:, None]
    assert_allclose(rot.rotvec_from_quat(rot.quat_from_rotvec(v)), v, atol=1e-10)
    assert_allclose(rot.quat_from_rotvec(v), rot.canonical(rot.quat_from_rotation(Rotation.from_rotvec(v))), atol=1e-12)


def test_euler_zyx_matches_scipy_intrinsic(rng):
    az, el, ro = rng.uniform(-np.pi, np.pi, 30), rng.uniform(-1.5, 1.5, 30), rng.uniform(-np.pi, np.pi, 30)
    q = rot.quat_from_euler_zyx(az, el, ro)
    expected = Rotation.from_euler("ZYX", np.stack([az, el, ro], 1)).as_matrix()
    assert_allclose(rot.matrix_from_quat(q), expected, atol=1e-12)
    assert_allclose(rot.euler_zyx_from_quat(q), np.stack([az, el, ro], 1), atol=1e-9)


def test_bad_shape_rejected():
    with pytest.raises(ValueError, match="4 components"):
        rot.matrix_from_quat([1, 0, 0])


def test_matrix_to_quaternion_agrees_with_scipy_and_its_scalar_path_gives_the_same_bits():
    from scipy.spatial.transform import Rotation

    m = Rotation.random(2000, random_state=7).as_matrix()
    # the branches of Markley's method: trace largest, and each diagonal element largest (180° turns)
    m = np.concatenate([m, np.eye(3)[None], np.diag([1.0, -1, -1])[None], np.diag([-1.0, 1, -1])[None],
                        np.diag([-1.0, -1, 1])[None]])
    batch = rot.quat_from_matrix(m)
    scipy_q = rot.quat_from_rotation(Rotation.from_matrix(m))
    assert_allclose(np.abs(np.sum(batch * scipy_q, axis=1)), 1.0, atol=1e-12)  # the same rotations
    assert np.all(batch[:, 0] >= 0)
    one_by_one = np.array([rot.quat_from_matrix(mi) for mi in m])  # the scalar path
    assert np.array_equal(one_by_one, batch)
    assert_allclose(rot.matrix_from_quat(batch), m, atol=1e-12)
