import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.calib import rotations as rot
from arreg.calib.hand_eye import (AX_XB_METHODS, AX_YB_CHOICES, calibrate_hand_eye, residuals_between,
                            solve_ax_xb, solve_ax_yb)
from arreg.calib.transforms import invert_transform, transform_from_pq


def random_transforms(rng, n, max_angle=np.pi, scale_m=0.5):
    rv = rng.normal(size=(n, 3))
    rv *= (rng.uniform(0.2, 1.0, size=(n, 1)) * max_angle) / np.linalg.norm(rv, axis=1, keepdims=True)
    return transform_from_pq(rng.normal(scale=scale_m, size=(n, 3)), rot.quat_from_rotvec(rv))


def perturb(rng, m, angle_deg, dist_m):
    noise = transform_from_pq(rng.normal(scale=dist_m, size=(len(m), 3)),
                              rot.quat_from_rotvec(rng.normal(scale=np.radians(angle_deg), size=(len(m), 3))))
    return m @ noise


def head_stations(rng, n=15):
    """A head rig: board fixed in the transmitter frame, camera rigid on the receiver."""
    cam2receiver = random_transforms(rng, 1, 1.0, 0.05)[0]
    board2transmitter = random_transforms(rng, 1, 1.0, 0.5)[0]
    receiver2transmitter = random_transforms(rng, n, 0.8, 0.3)
    board2cam = invert_transform(receiver2transmitter @ cam2receiver) @ board2transmitter
    return cam2receiver, board2transmitter, receiver2transmitter, board2cam


def rot_err_deg(a, b):
    return residuals_between(a[None], b[None]).rotation_deg[0]


def trans_err_m(a, b):
    return residuals_between(a[None], b[None]).translation_m[0]


@pytest.mark.parametrize("method", list(AX_XB_METHODS))
def test_calibrate_hand_eye_exact_on_noise_free_stations(rng, method):
    cam2receiver, _, receiver2transmitter, board2cam = head_stations(rng)
    x = calibrate_hand_eye(receiver2transmitter, board2cam, method)
    assert_allclose(x, cam2receiver, atol=1e-6)


@pytest.mark.parametrize("method", list(AX_XB_METHODS))
def test_solve_ax_xb_exact_on_motions(rng, method):
    cam2receiver, _, g, t = head_stations(rng)
    a = invert_transform(g[0]) @ g[1:]
    b = t[0] @ invert_transform(t[1:])
    x, res = solve_ax_xb(a, b, method)
    assert_allclose(x, cam2receiver, atol=1e-6)
    assert res.rotation_deg.shape == (len(a),)
    assert np.max(res.rotation_deg) < 1e-4 and np.max(res.translation_m) < 1e-6


@pytest.mark.parametrize("method", AX_YB_CHOICES)
def test_solve_ax_yb_exact_on_noise_free_stations(rng, method):
    cam2receiver, board2transmitter, g, board2cam = head_stations(rng)
    x, y, res = solve_ax_yb(board2cam, invert_transform(g), method)
    assert_allclose(x, invert_transform(board2transmitter), atol=1e-6)
    assert_allclose(y, invert_transform(cam2receiver), atol=1e-6)
    assert np.max(res.translation_m) < 1e-6


@pytest.mark.parametrize("method", ["park", "horaud", "tsai"])
def test_ax_xb_with_noise_is_close(method):
    rng = np.random.default_rng(3)
    cam2receiver, _, g, t = head_stations(rng, 40)
    x = calibrate_hand_eye(perturb(rng, g, 0.2, 0.5e-3), perturb(rng, t, 0.05, 0.2e-3), method)
    assert rot_err_deg(x, cam2receiver) < 0.3
    assert trans_err_m(x, cam2receiver) < 3e-3
    # and noise does move it: the test can tell a solver from a copy of the truth
    assert rot_err_deg(x, cam2receiver) > 1e-4


@pytest.mark.parametrize("method", ["shah", "lsq", "auto"])
def test_ax_yb_with_noise_is_close(method):
    rng = np.random.default_rng(4)
    cam2receiver, board2transmitter, g, t = head_stations(rng, 40)
    x, y, res = solve_ax_yb(perturb(rng, t, 0.05, 0.2e-3), invert_transform(perturb(rng, g, 0.2, 0.5e-3)), method)
    assert rot_err_deg(y, invert_transform(cam2receiver)) < 0.3
    assert trans_err_m(y, invert_transform(cam2receiver)) < 3e-3
    assert rot_err_deg(x, invert_transform(board2transmitter)) < 0.3
    assert res.summary()["rotation_rms_deg"] > 0


def test_lsq_residual_not_worse_than_its_start():
    rng = np.random.default_rng(5)
    _, _, g, t = head_stations(rng, 20)
    a, b = perturb(rng, t, 0.3, 1e-3), invert_transform(perturb(rng, g, 0.5, 2e-3))
    cost = lambda r: np.sum(r.translation_m ** 2) + np.sum((0.2 * np.radians(r.rotation_deg)) ** 2)
    _, _, shah = solve_ax_yb(a, b, "shah")
    _, _, lsq = solve_ax_yb(a, b, "lsq")
    assert cost(lsq) <= cost(shah) + 1e-12


def test_bad_input_is_refused(rng):
    _, _, g, t = head_stations(rng, 5)
    with pytest.raises(ValueError, match="at least 3"):
        calibrate_hand_eye(g[:2], t[:2])
    with pytest.raises(ValueError, match="same length"):
        solve_ax_yb(t, g[:4])
    with pytest.raises(ValueError, match=r"\(N, 4, 4\)"):
        solve_ax_xb(g[:, :3], t[:, :3])
    with pytest.raises(ValueError, match="unknown hand-eye method"):
        calibrate_hand_eye(g, t, "magic")
    with pytest.raises(ValueError, match="unknown robot-world method"):
        solve_ax_yb(t, g, "magic")
