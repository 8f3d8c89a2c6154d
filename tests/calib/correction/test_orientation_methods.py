"""Orientation-aware correction methods on synthetic data with a known coil-like error.

The synthetic error is the structure a receiver with imperfect coils produces: a smooth
function of position plus terms linear in the entries of ``R·E·Rᵀ`` whose size varies
slowly with position. The 3D table can only remove the first part.
"""
import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.calib import rotations as rot
from arreg.calib.correction import build_model, load_model, method_names, save_model
from arreg.calib.metrics import orientation_error_deg, position_error_m
from arreg.calib.samples import SampleSet

NEW_METHODS = ("orientation-lut", "orientation-poly")
TRAIN_N = 4000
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
    train = synthetic_samples(TRAIN_N, seed=1)
    return {m: build_model(m, train, bound=False) for m in ("lut",) + NEW_METHODS}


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


@pytest.mark.parametrize("method", NEW_METHODS)
def test_makes_fewer_samples_worse_than_the_3d_table(trained, test_set, method):
    test = test_set.subset(trained["lut"].inside(test_set.tracker_position_m))
    raw_pos = position_error_m(test.tracker_position_m, test.truth_position_m)
    raw_ori = orientation_error_deg(test.tracker_quat_wxyz, test.truth_quat_wxyz)
    (lut_pos, lut_ori), (pos, ori) = errors(trained["lut"], test), errors(trained[method], test)
    assert (pos > raw_pos).sum() <= (lut_pos > raw_pos).sum()
    assert (ori > raw_ori).sum() <= (lut_ori > raw_ori).sum()


@pytest.mark.parametrize("method", NEW_METHODS)
def test_correct_one_matches_the_batch(trained, test_set, method):
    model = trained[method]
    p, q = test_set.tracker_position_m[:20], test_set.tracker_quat_wxyz[:20]
    p[0] = [3.0, -2.0, 2.5]  # far outside: clamped path
    bp, bq = model.correct(p, q)
    for i in range(len(p)):
        op, oq = model.correct_one(p[i], q[i])
        assert_allclose(op, bp[i], atol=1e-6)  # the base table's scalar and batch slerps agree to ~1e-7
        assert_allclose(oq, bq[i], atol=1e-6)


@pytest.mark.parametrize("method", NEW_METHODS)
def test_save_load_round_trip(trained, test_set, method, tmp_path):
    model = trained[method]
    save_model(model, tmp_path / "m.npz")
    back = load_model(tmp_path / "m.npz")
    assert back.method == method and back.metadata == model.metadata
    a = model.correct(test_set.tracker_position_m, test_set.tracker_quat_wxyz)
    b = back.correct(test_set.tracker_position_m, test_set.tracker_quat_wxyz)
    assert_allclose(a[0], b[0], atol=0) and assert_allclose(a[1], b[1], atol=0)


def _max_jumps(model, n):
    """Largest change of position correction (m) and corrected rotation (deg) between neighbours
    of ``n`` points on a line through the volume and far beyond it (fixed measured orientation)."""
    t = np.linspace(-1.5, 1.5, n)[:, None]
    p = t * np.array([[1.3, 0.9, 0.7]]) + np.array([[0.01, -0.02, 0.1]])
    q = rot.quat_from_rotvec(np.repeat([[0.4, -1.1, 0.7]], len(p), axis=0))
    cp, cq = model.correct(p, q)
    assert np.all(np.isfinite(cp)) and np.all(np.isfinite(cq))
    return np.linalg.norm(np.diff(cp - p, axis=0), axis=1).max(), rot.angle_between_deg(cq[1:], cq[:-1]).max()


@pytest.mark.parametrize("method", NEW_METHODS)
def test_c0_across_cells_and_outside_the_data(trained, method):
    """Ten times finer steps give about ten times smaller changes: no jump anywhere on the line."""
    coarse, fine = _max_jumps(trained[method], 3001), _max_jumps(trained[method], 30001)
    assert fine[0] < 0.2 * coarse[0]
    assert fine[1] < 0.2 * coarse[1]


@pytest.mark.parametrize("method", NEW_METHODS)
def test_continuous_in_orientation(trained, method):
    model = trained[method]
    angles = np.linspace(0, 2 * np.pi, 5001)
    q = rot.quat_from_euler_zyx(angles, np.full_like(angles, 0.3), np.full_like(angles, -0.2))
    p = np.tile([0.2, 0.1, 0.1], (len(q), 1))
    cp, cq = model.correct(p, q)
    err = rot.quat_multiply(cq, rot.quat_conjugate(q))  # world-frame correction applied
    assert np.linalg.norm(np.diff(cp, axis=0), axis=1).max() < 1e-4
    assert rot.angle_between_deg(err[1:], err[:-1]).max() < 0.01


@pytest.mark.parametrize("method", NEW_METHODS)
def test_heavy_ridge_falls_back_to_the_3d_table(trained, test_set, method):
    model = build_model(method, synthetic_samples(TRAIN_N, seed=1), ridge=1e12, backfit=0, bound=False)
    p, q = test_set.tracker_position_m, test_set.tracker_quat_wxyz
    a, b = model.correct(p, q), trained["lut"].correct(p, q)
    assert_allclose(a[0], b[0], atol=1e-6)
    assert rot.angle_between_deg(a[1], b[1]).max() < 1e-4


def test_orientation_lut_falls_back_where_it_has_no_samples():
    """Samples only in x < 0: in the far x > 0 part of the grid the residual model holds zero."""
    train = synthetic_samples(4000, seed=3)
    train = train.subset(train.tracker_position_m[:, 0] < -0.2)
    model = build_model("orientation-lut", train, orientation_cutoff=0.2, bound=False)
    empty = model.arrays["weight"] == 0
    assert empty.any()
    assert_allclose(model.arrays["coef"][empty], 0.0, atol=0)


def test_base_table_parameters_are_passed_through():
    model = build_model("orientation-poly", synthetic_samples(800, seed=4), lut_resolution=0.1, degree=1, bound=False)
    assert model.base.metadata["params"]["resolution"] == 0.1
    assert model.metadata["params"]["degree"] == 1


@pytest.mark.parametrize("method", NEW_METHODS)
def test_unknown_parameter_is_rejected(method):
    with pytest.raises(ValueError, match="unknown parameter"):
        build_model(method, synthetic_samples(200, seed=5), resolutoin=0.1)


def test_bad_degree_is_rejected():
    with pytest.raises(ValueError, match="degree must be an integer"):
        build_model("orientation-poly", synthetic_samples(200, seed=5), degree=2.5)


@pytest.mark.parametrize("method", NEW_METHODS)
def test_inconsistent_file_arrays_are_rejected(trained, method):
    model = trained[method]
    arrays = model.to_arrays()
    arrays["coef"] = arrays["coef"][..., :-1]
    with pytest.raises(ValueError, match="coef"):
        type(model).from_arrays(arrays, model.metadata)


@pytest.mark.parametrize("method", NEW_METHODS)
def test_receiver_serial_is_recorded(method):
    model = build_model(method, synthetic_samples(300, seed=6), provenance={"receiver_serial": "RX-1"}, bound=False)
    assert model.metadata["receiver_serial"] == "RX-1"
    assert model.base.metadata["receiver_serial"] == "RX-1"


@pytest.mark.parametrize("method", NEW_METHODS)
def test_local_error_frame_works_too(test_set, method):
    train = synthetic_samples(2000, seed=7)
    lut = build_model("lut", train, error_frame="local", bound=False)
    model = build_model(method, train, error_frame="local", backfit=1, bound=False)
    assert model.error_frame == model.base.error_frame == "local"
    test = test_set.subset(lut.inside(test_set.tracker_position_m))
    assert errors(model, test)[1].mean() <= 0.5 * errors(lut, test)[1].mean()
    p, q = test.tracker_position_m[:3], test.tracker_quat_wxyz[:3]
    assert_allclose(model.correct_one(p[0], q[0])[1], model.correct(p, q)[1][0], atol=1e-6)
