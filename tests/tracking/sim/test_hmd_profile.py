"""The hmd orientation profile: the head rig's receiver orientations, and the default unchanged."""
import numpy as np
import pytest
from numpy.testing import assert_array_equal

from arreg.app.render.head_rig import HeadRig
from arreg.app.render.lab_scene import look_at
from arreg.calib import rotations as rot
from arreg.calib.errors import InputError
from arreg.calib.transforms import invert_transform
from arreg.tracking.sim.hmd_profile import HmdProfile
from arreg.tracking.sim.operator import generate_session, human_orientations, sample_orientations


def test_profile_is_the_rigs_look_at_view():
    """Each profile orientation is the receiver of the rig's camera at that eye direction and roll."""
    rig, prof = HeadRig.from_toml(), HmdProfile.from_rig(spread_deg=0.0)
    u = np.random.default_rng(0).random((25, 3))
    q = prof.orientations(u)
    b = rig.room2transmitter @ rig.board2room()
    for ui, qi in zip(u, q):
        az, tilt = (2 * ui[0] - 1) * np.pi, np.radians(10 + ui[1] * (rig.max_tilt_deg - 10))
        roll = np.radians((2 * ui[2] - 1) * rig.max_roll_deg)
        eye = 0.5 * np.array([np.sin(tilt) * np.cos(az), np.sin(tilt) * np.sin(az), np.cos(tilt)])
        up = np.array([-np.sin(roll), np.cos(roll), 0.0])
        w2c = look_at(b[:3, :3] @ eye + b[:3, 3], b[:3, 3], b[:3, :3] @ up)
        r2t = invert_transform(w2c) @ invert_transform(rig.cam2receiver)
        assert rot.angle_between_deg(qi, rot.quat_from_matrix(r2t[:3, :3])) < 1e-6
    assert prof.contains(q).all()


def test_profile_is_restricted():
    """hmd orientations are a small part of the human ones: few human draws fall in the set."""
    prof = HmdProfile.from_rig()
    u = np.random.default_rng(1).random((4000, 3))
    assert prof.contains(prof.orientations(u)).all()
    assert prof.contains(human_orientations(u, {"max_tilt_deg": 70.0, "elevation_sigma_deg": 25.0,
                                                 "roll_sigma_deg": 25.0})).mean() < 0.2


def test_session_profiles(unc_lab):
    """The default session is the human one bit for bit; hmd keeps positions' reach rules and its set."""
    default = generate_session(unc_lab, 50, seed=3)
    human = generate_session(unc_lab, 50, seed=3, profile="human")
    hmd = generate_session(unc_lab, 50, seed=3, profile="hmd")
    assert_array_equal(default.tracker_quat_wxyz, human.tracker_quat_wxyz)
    assert_array_equal(default.tracker_position_m, human.tracker_position_m)
    assert HmdProfile.from_rig().contains(hmd.tracker_quat_wxyz[:, 0]).mean() > 0.95  # tremor/drift may leave it
    r = np.linalg.norm(hmd.tracker_position_m[:, 0], axis=1)
    assert ((r >= 0.3 - 0.05) & (r <= 2.0 + 0.05)).all()


def test_bad_profile_and_rig(tmp_path):
    with pytest.raises(ValueError, match="unknown orientation profile 'hmdx'"):
        sample_orientations(np.zeros((1, 3)), {}, "hmdx")
    bad = tmp_path / "rig.toml"
    bad.write_text("[stations]\nmax_tilt_deg = 50.0\n")
    with pytest.raises(InputError, match="rig.toml: key cam2receiver: missing"):
        HmdProfile.from_rig(bad)
    bad.write_text("[cam2receiver]\neuler_zyx_deg = [0, 0,\n")
    with pytest.raises(InputError, match=r"rig.toml: line \d+, end of file: not TOML"):
        HmdProfile.from_rig(bad)
    bad.write_text("[cam2receiver]\neuler_zyx_deg = 'a'\n[room2transmitter]\neuler_zyx_deg = [0, 0, 0]\n"
                   "[stations]\nmax_tilt_deg = 50.0\nmax_roll_deg = 10.0\n")
    with pytest.raises(InputError, match="bad head rig"):
        HmdProfile.from_rig(bad)
    with pytest.raises(InputError, match="none.toml: cannot open: no such file"):
        HmdProfile.from_rig(tmp_path / "none.toml")
