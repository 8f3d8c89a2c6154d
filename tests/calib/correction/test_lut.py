import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.calib import rotations as rot
from arreg.calib.correction import build_model
from arreg.calib.correction.evaluate import evaluate, reduction_percent
from arreg.calib.correction.lut_apply import CellTable
from arreg.calib.correction.lut_build import fill_invalid, resample, resample_loop
from arreg.calib.correction.resolution import table_resolution_error
from arreg.calib.correction.synthetic import make_samples


@pytest.fixture(scope="module")
def lut(train_world):
    return build_model("lut", train_world, bound=False)


def test_lut_removes_most_error_on_held_out_data(lut, test_world):
    r = evaluate(lut, test_world)
    assert r["inside"] > 400
    assert reduction_percent(r, "position_mm") > 80
    assert reduction_percent(r, "orientation_deg") > 80


def test_vectorised_resampling_matches_the_per_point_loop(rng, train_world):
    grid = rng.uniform(-0.5, 0.5, (60, 3))
    d = train_world.truth_position_m - train_world.tracker_position_m
    q = rot.quat_from_rotvec(rng.normal(0, 0.02, (len(d), 3)))
    args = (train_world.tracker_position_m, d, q, 0.05, 0.15, 2, 0.01)
    fast, slow = resample(grid, *args), resample_loop(grid, *args)
    assert_allclose(fast.count, slow.count)
    assert_allclose(fast.weight, slow.weight, rtol=1e-12)
    assert_allclose(fast.delta_m, slow.delta_m, atol=1e-12)
    assert_allclose(rot.angle_between_deg(fast.error_quat_wxyz, slow.error_quat_wxyz), 0, atol=1e-6)
    assert fast.valid.any() and (~fast.valid).any()


def test_batch_matches_single_and_generic_slerp(lut, rng):
    p = rng.uniform(-0.7, 0.7, (300, 3))
    q = rot.normalize(rng.normal(size=(300, 4)))
    cp, cq = lut.correct(p, q)
    for i in range(0, 300, 37):
        p1, q1 = lut.correct_one(p[i], q[i])
        assert_allclose(p1, cp[i], rtol=0, atol=1e-6)  # batch path is a float64 numba kernel
        assert_allclose(rot.angle_between_deg(q1, cq[i]), 0, atol=1e-5)
    # the paper's slerp sequence, written with the generic slerp
    vals, t = lut.table.corners(p)
    qs = vals[:, :, 3:]
    qx = [rot.quat_slerp(qs[:, k], qs[:, k + 4], t[:, 0]) for k in range(4)]
    qy = [rot.quat_slerp(qx[k], qx[k + 2], t[:, 1]) for k in range(2)]
    expect = rot.quat_slerp(qy[0], qy[1], t[:, 2])
    _, got = lut.correction_at(p)
    assert_allclose(rot.angle_between_deg(got, expect), 0, atol=1e-5)  # generic slerp loses ~1e-7 deg near 0


def test_wide_angle_corners_use_exact_slerp():
    d = np.zeros((2, 2, 2, 3))
    q = np.tile(rot.IDENTITY_WXYZ, (2, 2, 2, 1))
    q[1] = rot.quat_from_rotvec([0.0, 0.0, 1.2])  # 69 degrees between x neighbours
    table = CellTable(np.zeros(3), 1.0, d, q)
    _, got = table.interpolate(np.array([[0.25, 0.5, 0.5]]))
    assert_allclose(rot.rotvec_from_quat(got), [[0, 0, 0.3]], rtol=0, atol=1e-6)


def test_correction_is_continuous_across_cells_and_outside(lut):
    g = lut.grid
    face = g.origin_m + g.resolution_m * np.array([10.0, 10.4, 10.7])
    eps = np.array([1e-9, 0, 0])
    a, qa = lut.correction_at(np.stack([face - eps, face + eps]))
    assert_allclose(a[0], a[1], atol=1e-8)
    assert rot.angle_between_deg(qa[0], qa[1]) < 1e-5
    # Along a line leaving the grid the correction changes by small steps, no jumps.
    line = np.linspace(g.origin_m - 0.5, g.origin_m + 0.5 * g.resolution_m * np.array(g.shape), 4000)
    d, _ = lut.correction_at(line)
    assert np.abs(np.diff(d, axis=0)).max() < 2e-3


def test_invalid_points_filled_smoothly_from_valid_ones():
    valid = np.zeros((9, 9, 9), bool)
    valid[:3] = True
    values = np.zeros((9, 9, 9, 1))
    values[:3, ..., 0] = np.arange(3)[:, None, None]
    out = fill_invalid(values, valid)
    assert np.isfinite(out).all()
    assert_allclose(out[:3], values[:3])
    steps = np.abs(np.diff(out[..., 0], axis=0))
    assert steps.max() <= 1.0 + 1e-12
    with pytest.raises(ValueError, match="no valid grid point"):
        fill_invalid(values, np.zeros_like(valid))


def test_inside_is_false_far_from_data(lut):
    assert lut.inside(np.zeros((1, 3)))[0]
    assert not lut.inside(np.array([[5.0, 0, 0]]))[0]


def test_corner_options_agree_with_slerp_closely(train_world, test_world):
    base = evaluate(build_model("lut", train_world, bound=False), test_world)
    for corners in ("svd", "gaussian"):
        r = evaluate(build_model("lut", train_world, corners=corners, bound=False), test_world)
        assert abs(r["position_mm"]["after"]["mean"] - base["position_mm"]["after"]["mean"]) < 0.5
        assert abs(r["orientation_deg"]["after"]["mean"] - base["orientation_deg"]["after"]["mean"]) < 0.05


def test_error_frame_matching_the_data_corrects_better():
    for truth in ("local", "world"):
        train = make_samples(2000, seed=3, frame=truth, radius_m=0.5)
        test = make_samples(400, seed=4, frame=truth, radius_m=0.45)
        after = {f: evaluate(build_model("lut", train, error_frame=f, bound=False), test)["orientation_deg"]["after"]["mean"]
                 for f in ("local", "world")}
        other = "world" if truth == "local" else "local"
        assert after[truth] < 0.5 * after[other]


def test_resolution_metric_is_small_for_a_smooth_field(lut):
    r = table_resolution_error(lut)
    assert r["points"] > 100
    assert 0 < r["position_mm_mean"] < 2.0
    assert 0 < r["orientation_deg_mean"] < 0.2


def test_bad_parameters_rejected(train_world):
    with pytest.raises(ValueError, match="unknown lut parameter"):
        build_model("lut", train_world, radius=3)
    with pytest.raises(ValueError, match="unknown correction method"):
        build_model("spline", train_world)
    with pytest.raises(ValueError, match="error frame"):
        build_model("lut", train_world, error_frame="body")
    with pytest.raises(ValueError, match="no sample passes"):
        build_model("lut", train_world, max_noise_pos=0.0)


def test_single_reading_matches_batch_in_the_local_frame(train_world, rng):
    model = build_model("lut", train_world, error_frame="local", bound=False)
    p = rng.uniform(-0.6, 0.6, (20, 3))
    q = rot.normalize(rng.normal(size=(20, 4)))
    cp, cq = model.correct(p, q)
    for i in range(20):
        p1, q1 = model.correct_one(p[i], q[i])
        assert_allclose(p1, cp[i], rtol=0, atol=1e-6)
        assert rot.angle_between_deg(q1, cq[i]) < 1e-5


def test_fill_stays_within_the_valid_values_on_a_sparse_mask(rng):
    # regression: uniform_filter's running sums left ~1e-17 "weights" where no neighbour
    # was known, and dividing by them filled cells with values of 1e17
    valid = rng.uniform(size=(30, 25, 20)) < 0.03
    values = rng.normal(size=(30, 25, 20, 3))
    out = fill_invalid(values, valid)
    assert out.min() >= values[valid].min() - 1e-9 and out.max() <= values[valid].max() + 1e-9
    assert_allclose(out[valid], values[valid])
