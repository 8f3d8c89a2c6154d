"""Inverting the measurement model: with the lab's own parameters it gives back the true pose."""
from dataclasses import replace

import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.app.studies.orientation_dependence import random_poses
from arreg.calib import rotations as rot
from arreg.calib.physics.measurement_model import MeasurementParams
from arreg.calib.physics.pose_inversion import PoseInverter
from arreg.tracking.resources import lab_path
from arreg.tracking.sim.distorters import FloorImage
from arreg.tracking.sim.lab import Lab


@pytest.fixture(scope="module", params=[(2.25, 0.565), (1.8, 0.8)], ids=["unc-floor", "near-strong-floor"])
def exact(request):
    """A lab the model describes exactly (its floor only), its parameters, and noise-free readings."""
    depth, k = request.param
    base = Lab.from_toml(lab_path("unc-lab"))
    lab = replace(base, distorters=(FloorImage(depth, k),))
    p, q = random_poses(lab, 1500, seed=3)
    pm, qm = lab.measure_from_normals(p, q, None, quantize=False)
    scale = np.trace(lab.transmitter_matrix) / 3
    params = MeasurementParams(lab.receiver.coil_matrix * scale, lab.transmitter_matrix / scale, depth, k)
    return params, p, q, pm, qm


def test_exact_model_gives_back_the_true_pose(exact):
    """Including corrections of over 10 cm where the floor is strong (the limited Newton steps)."""
    params, p, q, pm, qm = exact
    inverter = PoseInverter(params)
    pc, qc = inverter.invert(pm, qm)
    assert inverter.last_unconverged == 0
    assert np.linalg.norm(pm - p, axis=1).max() > 0.05
    assert np.linalg.norm(pc - p, axis=1).max() < 1e-6
    assert rot.angle_between_deg(qc, q).max() < 1e-4


def test_one_reading_matches_the_batch(exact):
    params, _, _, pm, qm = exact
    inverter = PoseInverter(params)
    bp, bq = inverter.invert(pm[:30], qm[:30])
    for i in range(30):
        op, oq = inverter.invert_one(pm[i], qm[i])
        assert_allclose(op, bp[i], atol=1e-12) and assert_allclose(oq, bq[i], atol=1e-12)


def test_ideal_parameters_change_nothing():
    rng = np.random.default_rng(0)
    p = rng.uniform([-0.5, -0.5, 0.5], [0.5, 0.5, 1.5], (100, 3))
    q = rot.canonical(rot.normalize(rng.normal(size=(100, 4))))
    pc, qc = PoseInverter(MeasurementParams.ideal()).invert(p, q)
    assert_allclose(pc, p, atol=1e-12)
    assert rot.angle_between_deg(qc, q).max() < 1e-6


@pytest.mark.parametrize("iterations", [1, 8])
def test_a_reading_that_does_not_converge_keeps_its_pose(iterations):
    """At the floor image's own point the model is singular (one step does not converge far from
    it either): the reading passes through unchanged, without an error."""
    params = MeasurementParams(np.eye(3) * 1.1, np.eye(3), 0.3, 0.99)
    p = np.array([[0.0, 0.0, 0.6], [0.3, 0.2, 1.4]])
    q = np.array([[1.0, 0.0, 0.0, 0.0], [0.9, 0.1, 0.3, 0.2]])
    inverter = PoseInverter(params, iterations=iterations)
    pc, qc = inverter.invert(p, q)
    assert inverter.last_unconverged == (2 if iterations == 1 else 1)
    assert_allclose(pc[0], p[0]) and assert_allclose(qc[0], q[0])
    assert_allclose(inverter.invert_one(p[0], q[0])[0], p[0])
