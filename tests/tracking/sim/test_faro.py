import dataclasses

import numpy as np
from numpy.testing import assert_allclose

from arreg.calib import rotations as rot
from arreg.calib.transforms import Pose
from arreg.tracking.sim.operator import human_orientations


def test_read_and_resolve_the_loop_round_trip(unc_lab, rng):
    faro = dataclasses.replace(unc_lab.faro, position_sigma_m=0.0, angle_sigma_rad=0.0)
    p = rng.uniform([-0.5, -0.5, 0.5], [0.5, 0.5, 1.3], (100, 3))
    q = human_orientations(rng.random((100, 3)), unc_lab.config["operator"])
    tip_p, tip_e = faro.read(p, q, rng)
    assert tip_p.shape == (100, 3) and tip_e.shape == (100, 3)
    pos, quat = faro.tip2base_to_receiver2transmitter(tip_p, tip_e)
    assert_allclose(pos, p, atol=1e-12)
    assert rot.angle_between_deg(quat, q).max() < 1e-9


def test_loop_composes_like_poses(unc_lab, rng):
    faro = unc_lab.faro
    tip = Pose(rng.normal(size=3) * 0.5, rot.normalize(rng.normal(size=4)), "tip", "base")
    r2t = faro.base2transmitter @ tip @ faro.receiver2tip
    e = rot.euler_zyx_from_quat(tip.quat_wxyz)
    pos, quat = faro.tip2base_to_receiver2transmitter(tip.position_m[None], e[None])
    assert_allclose(pos[0], r2t.position_m, atol=1e-12)
    assert rot.angle_between_deg(quat[0], r2t.quat_wxyz) < 1e-9
    assert r2t.name == "receiver2transmitter"
    # estimated transforms can be passed in instead of the truth
    other = Pose(faro.base2transmitter.position_m + [0.01, 0, 0], faro.base2transmitter.quat_wxyz, "base", "transmitter")
    pos2, _ = faro.tip2base_to_receiver2transmitter(tip.position_m[None], e[None], base2transmitter=other)
    assert_allclose(pos2[0] - pos[0], [0.01, 0, 0], atol=1e-12)


def test_noise_matches_the_faro_spec(unc_lab, rng):
    faro = unc_lab.faro
    p = np.repeat([[0.2, 0.1, 0.9]], 20000, 0)
    q = np.repeat([[1.0, 0, 0, 0]], 20000, 0)
    tip_p, tip_e = faro.read(p, q, rng)
    assert_allclose(tip_p.std(axis=0), 0.00023, rtol=0.05)  # 0.46 mm at 2 sigma
    assert_allclose(tip_e.std(axis=0), np.radians(0.02), rtol=0.05)
    base_dist = np.linalg.norm(faro.base2transmitter.position_m)
    assert 0.9 < base_dist < 1.2  # about a metre below the transmitter
    assert faro.base2transmitter.position_m[2] > 0.9
