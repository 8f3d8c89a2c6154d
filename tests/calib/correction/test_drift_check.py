"""The drift check's statistic on synthetic residuals with a known law (a stand-in model and bound)."""
import numpy as np
import pytest

from arreg.calib.correction.drift_check import (ALPHA, MIN_READINGS, RECALIBRATE, VALID, check_drift, null_residuals,
                                                thresholds)

SCALE_M = 0.002


class StandInBound:
    """A bound with one scale everywhere; calibration residuals N(0, SCALE_M^2) per axis."""

    def __init__(self, rng, n_cal=4000):
        self.calibration = {"position_m": rng.uniform(-0.5, 0.5, (n_cal, 3)), "quat_wxyz": np.tile([1.0, 0, 0, 0], (n_cal, 1)),
                            "pos_residual_m": rng.normal(0, SCALE_M, (n_cal, 3)),
                            "ori_residual_rotvec": np.zeros((n_cal, 3))}
        self.pos_quantile = float(np.sqrt(7.81))  # chi2(3) 95 %: |N(0, I3)| covers 95 %

    def scale(self, p, q):
        n = len(np.asarray(p).reshape(-1, 3))
        return np.full(n, SCALE_M), np.full(n, 0.01)


class StandInModel:
    """Identity correction with the stand-in bound (the interface of CorrectionModel that the check uses)."""

    NO_BOUND = "model has no error bound: rebuild it with 'arreg lut build'"

    def __init__(self, bound):
        self.bound = bound

    def correct_with_bound(self, p, q):
        scale, _ = self.bound.scale(p, q)
        return np.asarray(p, float), np.asarray(q, float), self.bound.pos_quantile * scale, np.zeros(len(scale))


@pytest.fixture(scope="module")
def model():
    return StandInModel(StandInBound(np.random.default_rng(0)))


def _session(rng, n=20, shift_m=(0.0, 0.0, 0.0), outliers=0):
    truth = rng.uniform(-0.4, 0.4, (n, 3))
    measured = truth - rng.normal(0, SCALE_M, (n, 3)) - np.asarray(shift_m)  # residual = truth - measured
    measured[:outliers] -= 4 * SCALE_M * np.sqrt(3)  # far beyond their bound
    return measured, np.tile([1.0, 0, 0, 0], (n, 1)), truth


def test_false_alarms_are_controlled_when_nothing_changed(model):
    rng = np.random.default_rng(1)
    alarms = [check_drift(model, *_session(rng)).verdict == RECALIBRATE for _ in range(400)]
    assert 0.005 < np.mean(alarms) <= ALPHA + 0.02  # Bonferroni + a discrete count: somewhat under alpha


def test_a_coherent_shift_of_one_scale_is_caught_by_the_mean_statistic(model):
    rng = np.random.default_rng(2)
    results = [check_drift(model, *_session(rng, shift_m=(SCALE_M, 0, 0))) for _ in range(100)]
    assert np.mean([r.verdict == RECALIBRATE for r in results]) > 0.9
    assert np.mean(["mean residual vector" in r.reasons for r in results]) > 0.9
    assert np.mean([r.mean_residual_m[0] for r in results]) == pytest.approx(SCALE_M, rel=0.2)


def test_a_few_readings_far_beyond_their_bound_are_caught_by_the_count_and_located(model):
    rng = np.random.default_rng(3)
    p, q, truth = _session(rng, outliers=5)
    r = check_drift(model, p, q, truth, sample_id=np.arange(100, 120))
    assert r.verdict == RECALIBRATE and "exceedance count" in r.reasons
    assert r.exceedances >= 5 and r.exceedance_threshold == 4
    region = r.moved_region()
    assert set(range(100, 105)) <= set(region["sample_ids"])
    assert np.all(np.array(region["box_min_m"]) <= region["centroid_m"])


def test_thresholds_are_reproducible_and_the_null_is_shrunk_to_the_bounds_quantile(model):
    a, b = thresholds(model.bound, 20), thresholds(model.bound, 20)
    assert a[1] == b[1] and a[2] == b[2]
    u = null_residuals(model.bound)
    assert np.quantile(np.linalg.norm(u, axis=1), 0.95) == pytest.approx(model.bound.pos_quantile)
    assert thresholds(model.bound, 10)[2] <= thresholds(model.bound, 40)[2]


def test_an_unchanged_session_is_valid(model):
    r = check_drift(model, *_session(np.random.default_rng(5)))
    assert r.verdict == VALID and r.reasons == [] and r.n == 20
    assert r.mean_statistic < r.mean_threshold and r.exceedances < r.exceedance_threshold
    assert r.max_statistic < r.max_threshold


def test_bad_input(model):
    p, q, truth = _session(np.random.default_rng(4), n=MIN_READINGS - 1)
    with pytest.raises(ValueError, match="at least 10"):
        check_drift(model, p, q, truth)
    with pytest.raises(ValueError, match="arreg lut build"):
        check_drift(StandInModel(None), *_session(np.random.default_rng(4)))


def test_one_reading_far_beyond_its_bound_is_caught_by_the_largest_residual(model):
    """Metal near one corner moves the one or two readings there (the mean and the count barely change)."""
    rng = np.random.default_rng(6)
    p, q, truth = _session(rng, outliers=1)
    p[0] -= 4 * SCALE_M * np.sqrt(3)  # 8 bound scales out, 2 x 4 before
    r = check_drift(model, p, q, truth)
    assert r.verdict == RECALIBRATE and "largest normalised residual" in r.reasons
    assert r.exceedances < r.exceedance_threshold and r.max_statistic > r.max_threshold
