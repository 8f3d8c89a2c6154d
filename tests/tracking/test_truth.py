import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.calib import rotations as rot
from arreg.tracking.resources import lab_path
from arreg.tracking.sim.lab import Lab
from arreg.tracking.truth import ReplayTruth, SimFaroTruth


def test_sim_faro_reads_what_the_arm_reports_and_closes_to_the_true_pose(rng):
    lab = Lab.from_toml(lab_path("unc-lab"))
    truth = SimFaroTruth(lab.faro, clock=lambda: 4.5)
    p = np.array([[0.1, 0.2, 0.8]] * 3)
    q = np.tile(rot.quat_from_euler_zyx(0.4, 0.1, -0.2), (3, 1))
    z = rng.standard_normal((3, 6))
    truth.hold(p, q, z)
    got = truth.read(3)
    tip_p, tip_e = lab.faro.read_from_normals(p, q, z)
    assert_allclose(got.position_m, tip_p)
    assert_allclose(got.t_host_s, 4.5)
    closed_p, closed_q = truth.aux.receiver2transmitter_pq(got.position_m, got.quat_wxyz)
    assert_allclose(closed_p, p, atol=0.003)  # the arm's noise, through the 0.3 m rod
    assert rot.angle_between_deg(closed_q, q).max() < 0.2
    with pytest.raises(RuntimeError, match="1 readings asked, 0 poses held"):
        truth.read(1)
    assert truth.describe()["kind"] == "simulated-faro"


def test_replay_reads_in_order_and_ends_clearly(rng):
    q = rot.normalize(rng.normal(size=(5, 4)))
    replay = ReplayTruth(rng.normal(size=(5, 3)), q, name="arm.log")
    assert_allclose(replay.read(3).quat_wxyz, q[:3])
    replay.seek(1)
    assert_allclose(replay.read(2).quat_wxyz, q[1:3])
    with pytest.raises(EOFError, match="arm.log: log ends after 5 readings"):
        replay.read(3)
    with pytest.raises(ValueError, match="differ in length"):
        ReplayTruth(np.zeros((2, 3)), q)
