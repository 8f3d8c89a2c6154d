"""The error bound's interface: shapes, NaN, outside-the-table widening, the scalar path, storage
in the model file (version 2, and version-1 files without a bound)."""
import json
import time

import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.calib.correction import build_model, load_model, method_names, save_model
from arreg.calib.correction.error_bound import CALIBRATION_KEYS, ErrorBound
from arreg.calib.errors import InputError


@pytest.fixture(scope="module")
def small(train_world):
    return train_world.subset(np.arange(1200))


@pytest.fixture(scope="module")
def lut(small):
    return build_model("lut", small)


def test_bound_shapes_and_its_parts(lut, test_world):
    p, q = test_world.tracker_position_m[:100], test_world.tracker_quat_wxyz[:100]
    pos95, ori95 = lut.bound.predict(p, q)
    assert pos95.shape == ori95.shape == (100,)
    assert np.all(pos95 > 0) and np.all(ori95 > 0)
    s_pos, s_ori = lut.bound.scale(p, q)
    assert_allclose(pos95, lut.bound.pos_quantile * s_pos)
    assert_allclose(ori95, lut.bound.ori_quantile * s_ori)
    # millimetres and a fraction of a degree for this synthetic distortion, not metres
    assert 1e-4 < np.median(pos95) < 0.02 and 1e-4 < np.median(ori95) < 0.05


def test_calibration_data_kept(lut, small):
    cal = lut.bound.calibration
    assert set(cal) == set(CALIBRATION_KEYS)
    m = len(cal["position_m"])
    assert 0 < m <= min(4000, len(small))
    assert cal["quat_wxyz"].shape == (m, 4) and cal["pos_residual_m"].shape == (m, 3)
    assert cal["ori_residual_rotvec"].shape == (m, 3)
    meta = lut.bound.metadata
    assert meta["folds"] >= 2 and 0.9 < meta["cv"]["pos_coverage"] < 1.0
    assert meta["method"].startswith("blocked-cv")


def test_nan_in_nan_out(lut):
    p = np.array([[0.1, 0.0, 0.0], [np.nan, 0.0, 0.0], [0.0, 0.0, 0.0]])
    q = np.array([[1.0, 0, 0, 0], [1.0, 0, 0, 0], [np.nan, 0, 0, 0]])
    pos95, ori95 = lut.bound.predict(p, q)
    assert np.isfinite(pos95[0]) and np.isnan(pos95[1:]).all() and np.isnan(ori95[1:]).all()
    assert all(np.isnan(v) for v in lut.bound.predict_one(p[1], q[1]))


def test_wider_but_finite_outside_the_table(lut):
    q = np.tile([1.0, 0, 0, 0], (4, 1))
    p = np.array([[0.0, 0.0, 0.0], [0.9, 0.0, 0.0], [2.0, 0.0, 0.0], [10.0, 0.0, 0.0]])
    pos95, ori95 = lut.bound.predict(p, q)
    assert np.all(np.diff(pos95) > 0) and np.all(np.diff(ori95) > 0)
    assert np.all(np.isfinite(pos95)) and pos95[-1] > 5 * pos95[0]


def test_scalar_path_matches_batch_and_is_cheap(lut, test_world):
    p, q = test_world.tracker_position_m[:200], test_world.tracker_quat_wxyz[:200]
    p = np.concatenate([p, [[1.5, -1.2, 0.3]]])  # one outside the grid
    q = np.concatenate([q, [[0.5, 0.5, 0.5, 0.5]]])
    pos95, ori95 = lut.bound.predict(p, q)
    one = np.array([lut.bound.predict_one(a, b) for a, b in zip(p, q)])
    assert_allclose(one[:, 0], pos95, rtol=1e-10)
    assert_allclose(one[:, 1], ori95, rtol=1e-10)
    start = time.perf_counter()
    for a, b in zip(p, q):
        lut.bound.predict_one(a, b)
    assert (time.perf_counter() - start) / len(p) < 200e-6  # aim 15 µs; loose for a loaded machine


def test_correct_with_bound_beside_correct(lut, test_world):
    p, q = test_world.tracker_position_m[:20], test_world.tracker_quat_wxyz[:20]
    pc, qc, pos95, ori95 = lut.correct_with_bound(p, q)
    want_p, want_q = lut.correct(p, q)
    assert_allclose(pc, want_p)
    assert_allclose(qc, want_q)
    assert_allclose(pos95, lut.bound.predict(p, q)[0])
    p1, q1, b1, o1 = lut.correct_one_with_bound(p[3], q[3])
    assert_allclose(p1, pc[3], atol=1e-12) and abs(b1 - pos95[3]) < 1e-12 and abs(o1 - ori95[3]) < 1e-12


def test_no_bound_is_refused(small, test_world):
    model = build_model("lut", small, bound=False)
    assert model.bound is None
    with pytest.raises(ValueError, match="model has no error bound: rebuild it with 'arreg lut build'"):
        model.correct_with_bound(test_world.tracker_position_m[:2], test_world.tracker_quat_wxyz[:2])
    with pytest.raises(ValueError, match="no error bound"):
        model.correct_one_with_bound(test_world.tracker_position_m[0], test_world.tracker_quat_wxyz[0])


def test_round_trip_keeps_the_bound(tmp_path, lut, test_world):
    save_model(lut, tmp_path / "m.npz")
    back = load_model(tmp_path / "m.npz")
    assert isinstance(back.bound, ErrorBound)
    p, q = test_world.tracker_position_m[:30], test_world.tracker_quat_wxyz[:30]
    for a, b in zip(lut.bound.predict(p, q), back.bound.predict(p, q)):
        assert_allclose(a, b)
    for k in CALIBRATION_KEYS:
        assert_allclose(back.bound.calibration[k], lut.bound.calibration[k])
    assert back.bound.metadata == json.loads(json.dumps(lut.bound.metadata))


def _rewrite(path, out, edit):
    with np.load(path) as npz:
        arrays = {k: npz[k] for k in npz.files}
    header = json.loads(arrays["header"].tobytes())
    edit(header, arrays)
    arrays["header"] = np.frombuffer(json.dumps(header).encode(), np.uint8)
    np.savez(out, **arrays)


def test_version_1_file_loads_without_bound(tmp_path, small):
    save_model(build_model("lut", small, bound=False), tmp_path / "m.npz")

    def to_v1(header, arrays):
        header["version"] = 1

    _rewrite(tmp_path / "m.npz", tmp_path / "v1.npz", to_v1)
    assert load_model(tmp_path / "v1.npz").bound is None


def test_bound_arrays_are_checked(tmp_path, lut):
    save_model(lut, tmp_path / "m.npz")

    def drop_grid(header, arrays):
        del arrays["bound_log_pos_grid"], header["sha256"]["bound_log_pos_grid"]

    _rewrite(tmp_path / "m.npz", tmp_path / "bad.npz", drop_grid)
    with pytest.raises(InputError, match="bound_log_pos_grid"):
        load_model(tmp_path / "bad.npz")

    def drop_header(header, arrays):
        del header["bound"]

    _rewrite(tmp_path / "m.npz", tmp_path / "bad2.npz", drop_header)
    with pytest.raises(InputError, match="bound"):
        load_model(tmp_path / "bad2.npz")


@pytest.mark.parametrize("method", method_names())
def test_every_method_gets_a_bound(small, test_world, method):
    model = build_model(method, small.subset(np.arange(700)))
    assert isinstance(model.bound, ErrorBound)
    pos95, ori95 = model.bound.predict(test_world.tracker_position_m[:50], test_world.tracker_quat_wxyz[:50])
    assert np.all(np.isfinite(pos95)) and np.all(np.isfinite(ori95))
