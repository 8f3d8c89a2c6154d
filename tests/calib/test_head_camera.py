import cv2
import numpy as np
import pytest

from arreg.calib import rotations as rot
from arreg.calib.hand_eye import residuals_between
from arreg.calib.head_camera import NoiseModel, Station, solve_head_camera
from arreg.calib.head_camera_checks import board_consistency, leave_one_out, station_warnings
from arreg.calib.transforms import invert_transform, transform_from, transform_from_pq

K = np.array([[600.0, 0, 319.5], [0, 600.0, 239.5], [0, 0, 1]])
DIST = np.array([-0.1, 0.02, 0, 0, 0])
g = np.linspace(-0.15, 0.15, 5)
BOARD = np.array([[x, y, 0.0] for x in g for y in g])
CAM2RECEIVER = transform_from_pq([0.04, -0.07, 0.03], rot.quat_from_euler_zyx(0.3, -0.2, 1.6))
BOARD2TRANSMITTER = transform_from(np.diag([1.0, -1, -1]), [0.3, 0.0, 1.2])


def look_at(eye, target, up):
    z = (target - eye) / np.linalg.norm(target - eye)
    x = np.cross(z, up)
    x /= np.linalg.norm(x)
    r = np.column_stack([x, np.cross(z, x), z])
    return transform_from(r.T, -r.T @ eye)


def rig(rng, n=20, px_noise=0.1, rot_noise_deg=0.0, pos_noise_m=0.0, max_tilt_deg=50, min_tilt_deg=10, max_roll=1.2):
    """Stations with tracker noise independent per station (the case averaging can beat)."""
    stations, truth_t, c_true = [], [], []
    b = BOARD2TRANSMITTER
    while len(stations) < n:
        tilt, az, d = np.radians(rng.uniform(min_tilt_deg, max_tilt_deg)), rng.uniform(0, 2 * np.pi), rng.uniform(0.4, 0.7)
        eye = np.array([np.sin(tilt) * np.cos(az), np.sin(tilt) * np.sin(az), np.cos(tilt)]) * d
        roll = rng.uniform(-max_roll, max_roll)
        t2c = look_at(b[:3, :3] @ eye + b[:3, 3], b[:3, 3], b[:3, :3] @ np.array([-np.sin(roll), np.cos(roll), 0]))
        board2cam = t2c @ b
        rvec = cv2.Rodrigues(board2cam[:3, :3])[0]
        uv = cv2.projectPoints(BOARD, rvec, board2cam[:3, 3], K, DIST)[0].reshape(-1, 2)
        r2t = invert_transform(t2c) @ invert_transform(CAM2RECEIVER)
        noise = transform_from_pq(rng.normal(scale=pos_noise_m, size=3),
                                  rot.quat_from_rotvec(rng.normal(scale=np.radians(rot_noise_deg), size=3)))
        measured = r2t.copy()
        measured[:3, :3] = noise[:3, :3] @ r2t[:3, :3]
        measured[:3, 3] += noise[:3, 3]
        stations.append(Station(measured, BOARD, uv + rng.normal(scale=px_noise, size=uv.shape)))
        c_true.append(board2cam)
    return stations, np.array(c_true)


def errors(x):
    r = residuals_between(x[None], CAM2RECEIVER[None])
    return r.rotation_deg[0], 1000 * r.translation_m[0]


@pytest.mark.parametrize("refinement", ["none", "pose", "reprojection", "joint"])
def test_noise_free_is_exact(rng, refinement):
    stations, _ = rig(rng, 8, px_noise=0.0)
    sol = solve_head_camera(stations, K, DIST, refinement)
    rot_err, trans_err = errors(sol.cam2receiver)
    assert rot_err < 1e-3 and trans_err < 1e-2
    assert sol.reprojection_rms_px < 1e-3
    assert set(sol.closed_forms) == {"tsai", "park", "horaud", "andreff", "daniilidis", "shah", "li"}


def test_joint_refinement_meets_targets_with_random_tracker_error():
    rng = np.random.default_rng(11)
    stations, _ = rig(rng, 20, px_noise=0.1, rot_noise_deg=0.5, pos_noise_m=0.0015)
    noise = NoiseModel(pixel_px=0.1, tracker_rotation_deg=0.5, tracker_position_m=0.0015)
    sol = solve_head_camera(stations, K, DIST, "joint", noise)
    rot_err, trans_err = errors(sol.cam2receiver)
    closed = min(errors(v["cam2receiver"])[1] for v in sol.closed_forms.values())
    print(f"head-camera (20 stations, tracker 0.5 deg / 1.5 mm random): joint {rot_err:.3f} deg {trans_err:.2f} mm; "
          f"best closed-form translation {closed:.2f} mm")
    assert rot_err <= 0.3 and trans_err <= 2.0
    assert trans_err < closed  # the refinement is what gets there
    assert sol.tracker_corrections.shape == (20, 6)


def test_checks_on_good_and_bad_stations(rng):
    stations, c = rig(rng, 10, rot_noise_deg=0.3, pos_noise_m=0.001)
    t = np.array([s.receiver2transmitter for s in stations])
    assert station_warnings(t, c) == []
    cons = board_consistency(t, CAM2RECEIVER, c)
    assert 0.1 < cons["rotation_rms_deg"] < 1.0 and cons["translation_max_mm"] < 15
    loo = leave_one_out(stations, K, DIST, "pose", NoiseModel(0.1, 0.3, 0.001))
    assert loo.shape == (10,) and np.all(loo > 0) and np.median(loo) < 20
    # all views straight down the board normal with the same roll: small rotations, fronto-parallel
    same, c_same = rig(rng, 5, min_tilt_deg=0.0, max_tilt_deg=1.0, max_roll=0.05)
    t_same = np.array([s.receiver2transmitter for s in same])
    warnings = " | ".join(station_warnings(t_same, c_same))
    assert "fronto-parallel" in warnings and "rotations too small" in warnings


def test_parallel_axes_warning():
    t = np.array([transform_from(rot.matrix_from_quat(rot.quat_from_rotvec([0, 0, a])), [0, 0, 0])
                  for a in np.radians([0, 30, 60, 90])])
    c = np.array([transform_from(rot.matrix_from_quat(rot.quat_from_rotvec([0.5, 0, 0])), [0, 0, 0.5])] * 4)
    assert any("parallel" in w for w in station_warnings(t, c))


def test_too_few_stations(rng):
    stations, c = rig(rng, 2)
    with pytest.raises(ValueError, match="at least 3 stations"):
        solve_head_camera(stations, K, DIST)
    with pytest.raises(ValueError, match="at least 3 stations"):
        station_warnings(np.array([s.receiver2transmitter for s in stations]), c)
    with pytest.raises(ValueError, match="unknown refinement"):
        solve_head_camera(stations * 2, K, DIST, "magic")
