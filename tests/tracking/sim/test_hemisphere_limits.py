"""The README's limits, the FOB hemisphere: a dipole field is even (T(-p) = T(p)), so the device reports
every position in its configured hemisphere. A receiver that crosses the hemisphere's plane is
reported mirrored through the transmitter (position negated), orientation unaffected; arreg cannot
unfold that from a reading, so calibration sessions must keep the receiver in the hemisphere."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.calib import rotations as rot
from arreg.tracking.resources import lab_path
from arreg.tracking.sim.lab import Lab
from arreg.calib.physics.ideal_solver import HEMISPHERES


@pytest.fixture(scope="module")
def lab():
    return Lab.from_toml(lab_path("undistorted"))


@pytest.mark.parametrize("hemisphere", ["lower", "forward", "left"])
def test_crossing_the_hemisphere_mirrors_the_position(lab, hemisphere):
    rng = np.random.default_rng(31)
    h = np.asarray(HEMISPHERES[hemisphere])
    p = rng.uniform(-0.6, 0.6, (200, 3))
    p = p[np.abs(p @ h) > 0.05]
    q = rot.normalize(rng.normal(size=(len(p), 4)))
    mp, mq = replace(lab, hemisphere=hemisphere).measure(p, q, rng)
    crossed = p @ h < 0
    assert crossed.any() and (~crossed).any()
    assert np.all(mp @ h > 0)  # always reported in the configured hemisphere
    expected = np.where(crossed[:, None], -p, p)
    assert_allclose(mp, expected, atol=0.002)  # the undistorted lab's small residual
    assert np.all(rot.angle_between_deg(mq, q) < 0.5)  # orientation is not flipped


def test_the_mirror_is_a_jump_at_the_plane(lab):
    rng = np.random.default_rng(32)
    above = np.array([[0.4, -0.3, 0.002]])
    below = above * [1, 1, -1]
    q = np.array([[1.0, 0.0, 0.0, 0.0]])
    a, _ = lab.measure(above, q, rng)
    b, _ = lab.measure(below, q, rng)
    # 4 mm apart in truth, reported 2 * |(x, y)| = 1 m apart
    assert np.linalg.norm(a - b) > 0.9
