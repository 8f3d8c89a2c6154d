import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.calib import rotations as rot
from arreg.calib.auxiliary import AuxiliaryTransforms
from arreg.calib.loop_calibration import (LOOP, calibrate_hand_eye_loop, calibrate_paper_loop, nearest_to_transmitter,
                                    pivot_calibration, recalibrate_corrected)
from arreg.calib.point_registration import square_corners
from arreg.calib.transforms import Pose, invert_transform, transform_from_pq, transform_points

TRUE = AuxiliaryTransforms(Pose([0.01, -0.02, 0.30], rot.quat_from_euler_zyx(0.3, -0.2, 0.1), "receiver", "tip"),
                           Pose([0.2, 0.1, 1.1], rot.quat_from_euler_zyx(1.2, 0.05, 3.0), "base", "transmitter"))


def _distort(receiver2transmitter, strength):
    """A smooth distortion that grows with distance, like the lab's (zero at the transmitter)."""
    p = receiver2transmitter[:, :3, 3]
    r = np.linalg.norm(p, axis=1, keepdims=True)
    out = receiver2transmitter.copy()
    out[:, :3, 3] = p + strength * r ** 3 * np.array([0.3, -0.2, 0.5])
    tilt = rot.matrix_from_quat(rot.quat_from_rotvec(strength * r ** 2 * np.array([[0.2, 0.1, -0.3]])))
    out[:, :3, :3] = tilt @ out[:, :3, :3]
    return out


def _session(rng, n=300, strength=0.0, noise_m=0.0):
    true_r2t = transform_from_pq(rng.uniform(-1.2, 1.2, (n, 3)), rot.normalize(rng.normal(size=(n, 4))))
    tip2base = invert_transform(TRUE.base2transmitter.as_matrix()) @ true_r2t @ invert_transform(TRUE.receiver2tip.as_matrix())
    fob = _distort(true_r2t, strength)
    fob[:, :3, 3] += rng.normal(scale=noise_m, size=(n, 3))
    return tip2base, fob, true_r2t


def _errors(est, truth):
    d = invert_transform(truth.as_matrix()) @ est.as_matrix()
    return np.linalg.norm(d[:3, 3]), rot.angle_between_deg(rot.quat_from_matrix(d[:3, :3]), rot.IDENTITY_WXYZ)


def test_exact_loop_is_recovered_and_closes(rng):
    tip2base, fob, _ = _session(rng, n=30)
    cal = calibrate_hand_eye_loop(tip2base, fob, count=None, method="shah")
    for est, truth in ((cal.aux.receiver2tip, TRUE.receiver2tip), (cal.aux.base2transmitter, TRUE.base2transmitter)):
        dp, da = _errors(est, truth)
        assert dp < 1e-6 and da < 1e-5
    g = cal.graph().add("tip", "base", tip2base).add("receiver", "transmitter", fob)
    assert g.check_loop(LOOP, tolerance_m=1e-6, tolerance_deg=1e-5).closed


def test_near_transmitter_poses_beat_all_poses_under_distortion(rng):
    tip2base, fob, _ = _session(rng, n=400, strength=0.03, noise_m=0.0005)
    near = calibrate_hand_eye_loop(tip2base, fob, count=60, method="lsq")
    everything = calibrate_hand_eye_loop(tip2base, fob, count=None, method="lsq")
    near_err = _errors(near.aux.receiver2tip, TRUE.receiver2tip)[0] + _errors(near.aux.base2transmitter, TRUE.base2transmitter)[0]
    all_err = (_errors(everything.aux.receiver2tip, TRUE.receiver2tip)[0]
               + _errors(everything.aux.base2transmitter, TRUE.base2transmitter)[0])
    assert near_err < 0.5 * all_err
    assert near_err < 0.01
    # Residuals describe the poses used and the loop check sees them.
    assert near.residuals.translation_m.shape == (60,)
    assert np.linalg.norm(fob[near.used, :3, 3], axis=1).max() <= np.sort(np.linalg.norm(fob[:, :3, 3], axis=1))[59]


def test_paper_procedure_from_square_touches(rng):
    tip2base, fob, _ = _session(rng, n=200, noise_m=0.0002)
    frame2transmitter = transform_from_pq([0.0, 0.0, -0.3], rot.quat_from_euler_zyx(0.1, 0, 0))
    corners = square_corners(0.8)
    touched = transform_points(invert_transform(TRUE.base2transmitter.as_matrix()) @ frame2transmitter, corners)
    fob_corners = transform_points(frame2transmitter, corners) + rng.normal(scale=0.0005, size=(4, 3))
    cal = calibrate_paper_loop(tip2base, fob, corners, touched, fob_corners, count=50)
    assert cal.procedure == "paper" and cal.frame2base.rms_m < 1e-9 and 0 < cal.frame2transmitter.rms_m < 0.001
    dp, da = _errors(cal.aux.base2transmitter, TRUE.base2transmitter)
    assert dp < 0.005 and da < 0.5
    assert cal.graph().has_frame("frame")


def test_recalibration_on_corrected_readings(rng):
    tip2base, fob, true_r2t = _session(rng, n=300, strength=0.03)
    first = calibrate_hand_eye_loop(tip2base, fob, count=None, method="lsq")
    again = recalibrate_corrected(tip2base, fob, lambda m: true_r2t, count=None, method="lsq")
    assert _errors(again.aux.receiver2tip, TRUE.receiver2tip)[0] < 1e-6
    assert _errors(first.aux.receiver2tip, TRUE.receiver2tip)[0] > 1e-4  # distortion biased the first pass


def test_nearest_selection_and_bad_input(rng):
    tip2base, fob, _ = _session(rng, n=20)
    d = np.linalg.norm(fob[:, :3, 3], axis=1)
    idx = nearest_to_transmitter(fob, count=5, max_distance_m=1.0)
    assert (np.diff(d[idx]) >= 0).all() and (d[idx] <= 1.0).all() and len(idx) <= 5
    with pytest.raises(ValueError, match="at least 3 poses"):
        calibrate_hand_eye_loop(tip2base, fob, max_distance_m=0.0)
    with pytest.raises(ValueError, match=r"\(N, 4, 4\)"):
        calibrate_hand_eye_loop(tip2base[:3], fob)
    bad = fob.copy()
    bad[0, 0, 3] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        calibrate_hand_eye_loop(tip2base, bad)


def test_pivot_finds_the_fixed_point(rng):
    p_local, p_world = np.array([0.01, 0.02, 0.3]), np.array([0.5, -0.2, 0.9])
    q = rot.normalize(rng.normal(size=(12, 4)))
    m = transform_from_pq(p_world - rot.rotate(q, p_local), q)
    local, world, rms = pivot_calibration(m)
    assert_allclose(local, p_local, atol=1e-10)
    assert_allclose(world, p_world, atol=1e-10)
    assert rms < 1e-10
    with pytest.raises(ValueError, match="enough axes"):
        pivot_calibration(transform_from_pq(rng.normal(size=(5, 3)), np.tile(rot.IDENTITY_WXYZ, (5, 1))))
