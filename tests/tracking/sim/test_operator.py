import numpy as np
from numpy.testing import assert_allclose, assert_array_equal

from arreg.calib.samples import summarize_samples
from arreg.tracking.sim.operator import collect_readings, generate_session, session_readings


def test_session_shapes_times_and_ranges(unc_lab):
    s = generate_session(unc_lab, 400, seed=3)
    assert s.tracker_position_m.shape == (400, 11, 3) and s.truth_quat_wxyz.shape == (400, 3, 4)
    assert_allclose(np.diff(s.tracker_time_s, axis=1), 1 / unc_lab.measurement_rate_hz)
    r = np.linalg.norm(s.tracker_position_m[:, 0], axis=1)
    assert np.all((r >= 0.3) & (r <= 2.0)) and np.all(s.tracker_position_m[:, 0, 2] > 0)
    tip, _ = unc_lab.faro.receiver2transmitter_to_tip2base(s.tracker_position_m[:, 0], s.tracker_quat_wxyz[:, 0])
    reach = np.linalg.norm(tip, axis=1)
    assert np.all((reach >= unc_lab.faro.min_reach_m) & (reach <= unc_lab.faro.reach_m + 0.01))
    # the paper's ~2.4 m^3 core is well covered
    lo, hi = unc_lab.config["volume"]["min_m"], unc_lab.config["volume"]["max_m"]
    inside = np.all((s.tracker_position_m[:, 0] >= lo) & (s.tracker_position_m[:, 0] <= hi), axis=1)
    assert inside.mean() > 0.3


def test_still_samples_barely_move_and_moving_ones_do(unc_lab):
    s = generate_session(unc_lab, 600, seed=4)
    spread = np.ptp(s.tracker_position_m, axis=1).max(axis=1)
    assert 0.1 < s.moving.mean() < 0.35
    assert spread[~s.moving].max() < 0.5e-3
    assert np.median(spread[s.moving]) > 5e-3


def test_sample_k_depends_only_on_seed_and_k(unc_lab):
    whole = generate_session(unc_lab, 30, seed=9)
    part = generate_session(unc_lab, 5, seed=9, first_sample=20)
    assert_array_equal(part.sample_id, np.arange(20, 25))
    assert_allclose(part.tracker_position_m, whole.tracker_position_m[20:25])
    assert_allclose(part.truth_normals, whole.truth_normals[20:25])
    a, b = session_readings(unc_lab, whole), session_readings(unc_lab, part)
    rows = np.isin(a.sample, part.sample_id)
    assert_allclose(a.position_m[rows], b.position_m)
    other = generate_session(unc_lab, 5, seed=10, first_sample=20)
    assert not np.allclose(other.tracker_position_m, part.tracker_position_m)


def test_collect_rejects_a_realistic_fraction(unc_lab):
    readings = collect_readings(unc_lab, 1500, seed=5, chunk=700)
    samples = summarize_samples(readings)
    rejected = 1 - samples.quiet_mask().mean()
    assert 0.07 < rejected < 0.22, rejected  # paper: 1787 / 12801 = 14 %
    quiet = samples.subset(samples.quiet_mask())
    err = np.linalg.norm(quiet.tracker_position_m - quiet.truth_position_m, axis=1)
    assert 0.015 < err.mean() < 0.06  # the paper's training set: 38.1 mm


def test_survey_session_is_the_averaged_quiet_samples(unc_lab):
    from arreg.tracking.sim.survey import run_survey

    s = run_survey(unc_lab, 30, seed=1, session_samples=300)["session"]
    assert s["paper"]["mean_position_mm"] == 38.1
    assert s["ours"]["samples"] == 300 and s["ours"]["n"] == 300 - s["ours"]["rejected"]
    assert 15 < s["ours"]["mean_position_mm"] < 60
