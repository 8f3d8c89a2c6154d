"""The measurement model against the simulator: it recovers the lab's coil matrices."""
from dataclasses import replace

import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.app.studies.orientation_dependence import collected_samples
from arreg.calib import rotations as rot
from arreg.calib.physics.measurement_model import (N_PARAMS, PARAM_NAMES, MeasurementParams, PairedReadings,
                                                  fit_measurement_model, predicted_measurement)
from arreg.tracking.resources import lab_path
from arreg.tracking.sim.distorters import FloorImage
from arreg.tracking.sim.lab import Lab


def _paired(samples):
    s = samples.subset(samples.quiet_mask())
    return PairedReadings(s.truth_position_m, rot.matrix_from_quat(s.truth_quat_wxyz), s.tracker_position_m,
                          rot.matrix_from_quat(s.tracker_quat_wxyz))


@pytest.fixture(scope="module")
def unc_lab():
    return Lab.from_toml(lab_path("unc-lab"))


@pytest.fixture(scope="module")
def unc_fit(unc_lab):
    return fit_measurement_model(_paired(collected_samples(unc_lab, 2500, seed=1)))


def test_vector_round_trip_keeps_the_mean_gain_of_the_transmitter():
    rng = np.random.default_rng(0)
    theta = np.r_[rng.normal(1, 0.01, 17), 2.1, 0.4, rng.normal(0, 1e-3, 36)]
    back = MeasurementParams.from_vector(theta)
    assert_allclose(back.to_vector(), theta, atol=1e-15)
    assert np.trace(back.transmitter_matrix) == pytest.approx(3.0)
    assert len(PARAM_NAMES) == N_PARAMS == 55


def test_prediction_is_the_simulators_sensed_matrix(unc_lab):
    """Same formula as the simulator's room with only its floor (no conduit, no CRTs)."""
    lab = replace(unc_lab, distorters=(FloorImage(2.25, 0.565),))
    rng = np.random.default_rng(1)
    p = rng.uniform([-0.5, -0.5, 0.5], [0.5, 0.5, 1.5], (50, 3))
    q = rot.normalize(rng.normal(size=(50, 4)))
    params = MeasurementParams(lab.receiver.coil_matrix, lab.transmitter_matrix, 2.25, 0.565)
    assert_allclose(predicted_measurement(params, p, rot.matrix_from_quat(q)), lab.sense(p, q), rtol=1e-12)


def test_fit_recovers_the_receiver_and_transmitter_of_the_unc_lab(unc_lab, unc_fit):
    """Conduits and CRTs are not in the model; the coil matrices still come out to 1e-3 (the
    common gain is the receiver's: the transmitter's mean diagonal is fixed to 1)."""
    scale = np.trace(unc_lab.transmitter_matrix) / 3
    assert_allclose(unc_fit.params.receiver_matrix, unc_lab.receiver.coil_matrix * scale, atol=1e-3)
    assert_allclose(unc_fit.params.transmitter_matrix, unc_lab.transmitter_matrix / scale, atol=1e-3)
    assert 1.8 < unc_fit.params.floor_depth_m < 2.6 and 0.2 < unc_fit.params.floor_coefficient < 0.8
    assert np.all(unc_fit.std[:17] < 1e-3) and unc_fit.condition < 1e3


def test_report_names_every_parameter_with_its_uncertainty(unc_fit):
    report = unc_fit.report()
    assert list(report["params"]) == list(PARAM_NAMES)
    assert all(set(v) == {"value", "std"} for v in report["params"].values())


def test_too_few_samples_are_refused(unc_lab):
    with pytest.raises(ValueError, match="cannot determine"):
        fit_measurement_model(_paired(collected_samples(unc_lab, 15, seed=1)))
