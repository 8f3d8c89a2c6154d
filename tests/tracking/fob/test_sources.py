import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.calib import rotations as rot
from arreg.calib.errors import InputError
from arreg.tracking.fob.driver import FobDriver
from arreg.tracking.fob.pose_sources import BIRD_SPACING_M, IdealLab, PushedPoseSource, TrajectorySource, load_lab
from arreg.tracking.fob.trajectory import head_motion, load_trajectory, read_trajectory
from arreg.tracking.fob.transport import open_sim_url
from arreg.tracking.readings import TrackerReadings

from .conftest import fast_config


class NoisyLab:
    """Test double with the arreg.tracking.sim.lab.Lab.measure signature: a fixed bias plus noise."""

    measurement_rate_hz = 100.0

    def measure(self, pos, quat, rng, quantize=True, t_s=None):
        assert not quantize  # the codec quantises; the lab must not do it twice
        return np.asarray(pos) + [0.01, 0.0, 0.0] + rng.normal(0, 1e-4, np.shape(pos)), np.asarray(quat)


def test_head_motion_is_smooth_periodic_and_below_the_transmitter():
    traj = head_motion()
    t = np.linspace(0, 40, 4001)
    p, q = traj.at(t)
    assert np.all(p[:, 2] > 0.4)  # Z down: below the transmitter
    assert np.max(np.linalg.norm(np.diff(p, axis=0), axis=1)) < 0.002  # < 0.2 m/s at 100 Hz
    assert_allclose(traj.at(3.0)[0], traj.at(23.0)[0], atol=1e-9)
    assert np.max(rot.angle_between_deg(q[1:], q[:-1])) < 0.5


def test_trajectory_csv_round_trip_and_errors(tmp_path):
    path = tmp_path / "traj.csv"
    path.write_text("# a test path\nt,x,y,z,qw,qx,qy,qz\n0,0.1,0,0.5,1,0,0,0\n2,0.3,0,0.5,0,0,0,1\n")
    traj = load_trajectory(str(path))
    p, q = traj.at(1.0)
    assert_allclose(p, [0.2, 0, 0.5])
    assert_allclose(rot.angle_between_deg(q, [1, 0, 0, 0]), 90.0, atol=1e-9)
    path.write_text("t,x,y,z,qw,qx,qy,qz\n0,0.1,0,0.5,1,0,0,0\n0,0.3,0,0.5,1,0,0,0\n")
    with pytest.raises(InputError, match="line 3: time must increase"):
        read_trajectory(path)
    path.write_text("t,x,y,z,qw,qx,qy,qz\n0,0.1,0,0.5,2,0,0,0\n")
    with pytest.raises(InputError, match="line 2: quaternion is not unit"):
        read_trajectory(path)
    path.write_text("t,x,y\n")
    with pytest.raises(InputError, match="header must be"):
        read_trajectory(path)


def test_trajectory_source_offsets_birds_and_goes_through_the_lab(rng):
    src = TrajectorySource(head_motion(), NoisyLab(), rng)
    (p2, _), (p3, _) = src.poses_at(1.0, [2, 3])
    true, _ = head_motion().at(1.0)
    assert_allclose(p2, true + [0.01, 0, 0], atol=5e-4)
    assert_allclose(p3 - p2, [0, BIRD_SPACING_M, 0], atol=1e-3)
    block = src.poses_at_times([1.0, 1.01], [2, 3])
    assert len(block) == 2 and len(block[0]) == 2


def test_pushed_source_measures_fresh_noise_each_reading(rng):
    src = PushedPoseSource(NoisyLab(), rng)
    src.push(0, [0.3, 0.1, 0.5], rot.IDENTITY_WXYZ)
    readings = np.array([src.poses_at(0.0, [0])[0][0] for _ in range(30)])
    assert np.all(np.std(readings, axis=0) > 2e-5)
    assert_allclose(readings.mean(axis=0), [0.31, 0.1, 0.5], atol=1e-4)
    src.push(0, [0.0, 0.0, 0.9], rot.IDENTITY_WXYZ)
    assert_allclose(src.poses_at(0.0, [0])[0][0], [0.01, 0, 0.9], atol=1e-3)


def test_sim_url_with_the_simulated_lab_reports_a_distorted_pose():
    port = open_sim_url("sim://unc-lab?birds=1&ert=1&trajectory=pushed&seed=1")
    fob = FobDriver(port, fast_config(ert=True))
    fob.initialize()
    true_p, true_q = np.array([0.5, 0.2, 0.6]), rot.quat_from_euler_zyx(0.3, 0.2, 0.1)
    port.emulator.source.push(2, true_p, true_q)
    pos = TrackerReadings.concat(fob.point() for _ in range(11)).position_m
    err = np.linalg.norm(pos.mean(axis=0) - true_p)
    assert 1e-4 < err < 0.3  # the lab distorts, but it is still the same neighbourhood
    assert np.ptp(pos, axis=0).max() < 0.02  # noisy, not wild
    assert load_lab("ideal").measurement_rate_hz > 0 and isinstance(load_lab("ideal"), IdealLab)


def test_sim_url_errors():
    with pytest.raises(InputError, match="unknown sim:// option"):
        open_sim_url("sim://ideal?bird=2")
    with pytest.raises(InputError, match="bad sim:// option"):
        open_sim_url("sim://ideal?birds=x")
