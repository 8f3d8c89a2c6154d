"""Orientation-aware correction methods on synthetic data with a known coil-like error.

The synthetic error is the structure a receiver with imperfect coils produces: a smooth
function of position plus terms linear in the entries of ``R·E·Rᵀ`` whose size varies
slowly with position. The 3D table can only remove the first part.
"""
import numpy as np
import pytest
from numpy.testing import assert_allclose

from calib import rotations as rot
from calib.correction import build_model, load_model, method_names, save_model
from calib.metrics import orientation_error_deg, position_error_m
from calib.samples import SampleSet

NEW_METHODS = ("orientation-lut", "orientation-poly")
E = np.array([[0.04, 0.02, -0.01], [-0.015, -0.03, 0.025], [0.01, -0.02, 0.05]])


def random_quats(rng, n):
    q = rng.normal(size=(n, 4))
    return rot.canonical(q / np.linalg.norm(q, axis=1, keepdims=True))


def synthetic_samples(n, seed, e=E):
    """SampleSet of ``n`` samples in a 1.2 x 1.2 x 0.8 m box; truth = measured + known error."""
    rng = np.random.default_rng(seed)
    true_p = rng.uniform([-0.6, -0.6, -0.3], [0.6, 0.6, 0.5], (n, 3))
    true_q = random_quats(rng, n)
    r = rot.matrix_from_quat(true_q)
    s = r @ e @ np.swapaxes(r, 1, 2)
    gain = 1.0 + 0.5 * true_p[:, :1]
    pos_err = 0.02 * np.sin(2.0 * true_p) + 0.3 * gain * s[:, :, 0] * np.array([1.0, 0.6, -0.4])
    rv_err = 0.03 * np.cos(1.5 * true_p) + 0.8 * gain * np.stack([s[:, 1, 2], s[:, 2, 0], s[:, 0, 1]], axis=1)
    meas_p = true_p - pos_err + rng.normal(0, 2e-4, (n, 3))
    meas_q = rot.quat_multiply(rot.quat_from_rotvec(-rv_err + rng.normal(0, 2e-4, (n, 3))), true_q)
    z = np.zeros(n)
    return SampleSet(np.arange(n), meas_p, meas_q, true_p, true_q, z, z, z, z, np.full(n, 11), np.full(n, 3))


def errors(model, samples):
    p, q = model.correct(samples.tracker_position_m, samples.tracker_quat_wxyz)
    return position_error_m(p, samples.truth_position_m), orientation_error_deg(q, samples.truth_quat_wxyz)


@pytest.fixture(scope="module")
def trained():
    train = synthetic_samples(6000, seed=1)
    return {m: build_model(m, train) for m in ("lut",) + NEW_METHODS}


@pytest.fixture(scope="module")
def test_set():
    return synthetic_samples(2000, seed=2)


def test_methods_are_registered():
    assert set(NEW_METHODS) <= set(method_names())


@pytest.mark.parametrize("method", NEW_METHODS)
def test_beats_the_3d_table_on_independent_data(trained, test_set, method):
    inside = trained["lut"].inside(test_set.tracker_position_m)
    test = test_set.subset(inside)
    lut_pos, lut_ori = errors(trained["lut"], test)
    pos, ori = errors(trained[method], test)
    raw_ori = orientation_error_deg(test.tracker_quat_wxyz, test.truth_quat_wxyz)
    assert ori.mean() <= 0.5 * lut_ori.mean()
    assert ori.mean() <= 0.25 * raw_ori.mean()
    assert pos.mean() <= 0.6 * lut_pos.mean()
