import dataclasses

import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.calib import rotations as rot
from arreg.tracking.sim.receiver import Receiver
from arreg.tracking.sim.survey import orientation_sweep, run_survey, survey_positions_in_shell
from arreg.tracking.sim.operator import human_orientations


def _poses(lab, rng, n, r0=0.3, r1=1.0):
    return survey_positions_in_shell(r0, r1, n, rng), human_orientations(rng.random((n, 3)), lab.config["operator"])


def test_undistorted_perfect_lab_is_exact_without_noise(ideal_lab, rng):
    p, q = _poses(ideal_lab, rng, 2000, 0.2, 2.0)
    pos, quat = ideal_lab.measure_from_normals(p, q, None, quantize=False)
    assert np.abs(pos - p).max() < 1e-6
    assert rot.angle_between_deg(quat, q).max() < 1e-4


def test_undistorted_lab_errors_sit_at_the_noise_floor(ideal_lab, rng):
    p, q = _poses(ideal_lab, rng, 2000)
    pos, quat = ideal_lab.measure(p, q, rng)
    err = np.linalg.norm(pos - p, axis=1)
    # 14-bit steps (0.45 mm, so up to 0.39 mm from rounding) plus sub-mm noise within 1 m
    assert err.mean() < 0.5e-3 and err.max() < 1.5e-3
    assert rot.angle_between_deg(quat, q).mean() < 0.05


def test_quantized_output_is_on_the_14_bit_grid(unc_lab, rng):
    p, q = _poses(unc_lab, rng, 100)
    pos, quat = unc_lab.measure(p, q, rng)
    step = 4 / 32768 * 144 * 0.0254
    assert_allclose(pos / step, np.round(pos / step), atol=1e-6)
    assert_allclose(np.linalg.norm(quat, axis=1), 1.0, atol=1e-12)


def test_measure_is_deterministic_given_a_seed(unc_lab, rng):
    p, q = _poses(unc_lab, rng, 50)
    a = unc_lab.measure(p, q, np.random.default_rng(7))
    b = unc_lab.measure(p, q, np.random.default_rng(7))
    c = unc_lab.measure(p, q, np.random.default_rng(8))
    assert_allclose(a[0], b[0]) and assert_allclose(a[1], b[1])
    assert not np.allclose(a[0], c[0])


def test_true_field_contract(unc_lab, rng):
    p, _ = _poses(unc_lab, rng, 7)
    f = unc_lab.true_field(p)
    assert f.shape == (7, 3, 3)
    ideal = np.stack([np.eye(3)] * 7)
    assert not np.allclose(f, ideal)
    assert unc_lab.receiver_serial == "UNC-RX-0417"
    assert 100 < unc_lab.measurement_rate_hz < 106


def test_unc_lab_meets_the_survey_targets(unc_lab):
    for seed in (0, 1, 2, 3):
        s = run_survey(unc_lab, 720, seed)["ours"]
        assert 20 <= s["mean_position_mm"] <= 40 and 100 <= s["max_position_mm"] <= 250, s
        assert 2.5 <= s["mean_orientation_deg"] <= 4.5 and 6 <= s["max_orientation_deg"] <= 10, s


def test_outdoors_meets_the_survey_targets(outdoors_lab):
    s = run_survey(outdoors_lab, 720, 0)["ours"]
    assert 7 <= s["mean_position_mm"] <= 11, s
    assert 1.6 <= s["mean_orientation_deg"] <= 2.8, s


def _orientation_spread(lab, rng, n_positions=60, k=16):
    """Noise-free readings at fixed positions in the volume, each turned through k operator
    orientations: (mean position spread about its own mean (m), mean orientation-error range (deg))."""
    lo, hi = lab.config["volume"]["min_m"], lab.config["volume"]["max_m"]
    p = np.repeat(lo + rng.random((n_positions, 3)) * (hi - lo), k, axis=0)
    q = human_orientations(rng.random((n_positions * k, 3)), lab.config["operator"])
    mp, mq = lab.measure_from_normals(p, q, None, quantize=False)
    mp = mp.reshape(n_positions, k, 3)
    oe = rot.angle_between_deg(mq, q).reshape(n_positions, k)
    return np.linalg.norm(mp - mp.mean(axis=1, keepdims=True), axis=2).mean(), np.ptp(oe, axis=1).mean()


def test_position_error_barely_depends_on_orientation_but_orientation_error_does(unc_lab, rng):
    # paper §6: position error depends on orientation "minimally if at all" (a position-indexed
    # table then removes ~80 % of it); §4.7: orientation error clearly does
    spread_m, ori_range_deg = _orientation_spread(unc_lab, rng)
    assert 1e-3 < spread_m < 4e-3, spread_m
    assert ori_range_deg > 1.0, ori_range_deg


def test_a_symmetric_free_receiver_error_is_orientation_independent_in_position(unc_lab, rng):
    # only the symmetric part S of C = g (I + S + A) moves the reported position with
    # orientation; the common gain and the triad's rotation A do not
    c = unc_lab.receiver.coil_matrix
    g = np.trace(c) / 3
    no_s = unc_lab.with_receiver(dataclasses.replace(unc_lab.receiver, coil_matrix=g * np.eye(3) + (c - c.T) / 2))
    spread_m, ori_range_deg = _orientation_spread(no_s, rng)
    assert spread_m < 0.4e-3, spread_m
    assert ori_range_deg > 1.0, ori_range_deg


def test_error_and_noise_grow_with_distance(unc_lab):
    rows = run_survey(unc_lab, 50, 3)["by_distance"]
    pos = [r["mean_position_mm"] for r in rows]
    noise = [r["median_noise_position_mm"] for r in rows]
    assert all(a < b for a, b in zip(pos, pos[1:])), pos
    assert all(a <= b for a, b in zip(noise, noise[1:])) and noise[-1] > 3 * noise[2], noise
    # still samples stay mostly under the paper's 20 mm cut-off, even at 2 m
    assert all(r["over_cutoff_fraction"] < 0.1 for r in rows)


def test_orientation_error_depends_coherently_on_orientation(unc_lab):
    az = np.arange(-180.0, 180.0, 15.0)
    el = np.arange(-60.0, 61.0, 15.0)
    grid = orientation_sweep(unc_lab, [0.3, 0.2, 1.0], az, el)
    assert grid.max() - grid.min() > 1.0
    # coherent: neighbouring orientations have similar errors (smooth function, not noise)
    step = np.abs(np.diff(grid, axis=1)).mean()
    assert step < 0.25 * (grid.max() - grid.min())


def test_a_perfect_receiver_makes_orientation_error_independent_of_orientation(unc_lab):
    # rotating the receiver only rotates its rows of the field matrix: the ideal-model fit, and so
    # the error angle, is the same - orientation dependence comes from the coil imperfection
    perfect = unc_lab.with_receiver(Receiver("p", np.eye(3), 0.0))
    grid = orientation_sweep(perfect, [0.3, 0.2, 1.0], np.arange(-180.0, 180.0, 30.0), np.arange(-60.0, 61.0, 30.0))
    assert grid.max() - grid.min() < 0.05  # only the 14-bit output rounding (~0.01 deg) varies
    assert grid.min() > 0.05  # the room's distortion is still there


def test_another_receiver_changes_the_error(unc_lab, rng):
    p, q = _poses(unc_lab, rng, 200)
    other = unc_lab.with_receiver(dataclasses.replace(unc_lab.receiver, serial="OTHER",
                                                      coil_matrix=unc_lab.receiver.coil_matrix.T))
    a = unc_lab.measure_from_normals(p, q, None)[1]
    b = other.measure_from_normals(p, q, None)[1]
    assert other.receiver_serial == "OTHER"
    assert rot.angle_between_deg(a, b).mean() > 0.5


@pytest.mark.parametrize("region", ["volume", "shell"])
def test_survey_positions_stay_in_their_region(unc_lab, region):
    from arreg.tracking.sim.survey import survey_positions

    lab = dataclasses.replace(unc_lab, config={**unc_lab.config,
                                               "survey": {**unc_lab.config["survey"], "region": region}})
    p = survey_positions(lab, 500, np.random.default_rng(0))
    if region == "volume":
        assert np.all(p >= lab.config["volume"]["min_m"]) and np.all(p <= lab.config["volume"]["max_m"])
    else:
        r = np.linalg.norm(p, axis=1)
        assert np.all((r >= 0.2 - 1e-12) & (r <= 2.0 + 1e-12) & (p[:, 2] > 0))


def test_measure_accepts_empty_and_single_poses(unc_lab, rng):
    pos, quat = unc_lab.measure(np.zeros((0, 3)), np.zeros((0, 4)), rng)
    assert pos.shape == (0, 3) and quat.shape == (0, 4)
    pos, quat = unc_lab.measure([0.1, 0.2, 0.8], [1.0, 0.0, 0.0, 0.0], rng)
    assert pos.shape == (1, 3) and quat.shape == (1, 4)
    assert np.linalg.norm(pos[0] - [0.1, 0.2, 0.8]) < 0.05


def test_lab_reports_poses_above_the_transmitter_mirrored(ideal_lab, rng):
    p = np.array([[0.3, -0.2, -0.6]])
    q = rot.normalize(rng.normal(size=(1, 4)))
    pos, quat = ideal_lab.measure_from_normals(p, q, None, quantize=False)
    assert_allclose(pos, -p, atol=1e-9)
    assert rot.angle_between_deg(quat, q)[0] < 1e-6


def test_position_noise_grows_as_r4_and_orientation_noise_as_r3(unc_lab):
    # constant field noise against an r^-3 signal: delta r / r = delta B / 3B
    direction = np.array([0.3, 0.2, 0.93]) / np.linalg.norm([0.3, 0.2, 0.93])
    q = np.repeat([[1.0, 0.0, 0.0, 0.0]], 4000, 0)
    std_p, std_o = [], []
    for r in (0.8, 1.6):
        p = np.repeat([r * direction], 4000, 0)
        pos, quat = unc_lab.measure(p, q, np.random.default_rng(1), quantize=False)
        std_p.append(np.linalg.norm(pos.std(axis=0)))
        std_o.append(rot.angle_between_deg(quat, rot.normalize(quat.mean(axis=0))).mean())
    assert 16 * 0.8 < std_p[1] / std_p[0] < 16 * 1.25
    assert 8 * 0.8 < std_o[1] / std_o[0] < 8 * 1.25
