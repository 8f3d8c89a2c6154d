"""The orientation study on the simulated lab, and the orientation-aware methods end to end."""
import tomllib

import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.app.studies import orientation_dependence as st
from arreg.tracking.resources import lab_path
from arreg.tracking.sim.config import load_lab_config
from arreg.tracking.sim.lab import Lab
from arreg.tracking.sim.receiver import Receiver

ANGLES = st.orientation_grid(az_step_deg=30.0, el_step_deg=30.0, rolls_deg=(-30.0, 30.0))  # 120


@pytest.fixture(scope="module")
def lab():
    return Lab.from_toml(lab_path("unc-lab"))


def test_receiver_b_lab_differs_from_unc_lab_only_in_its_receiver():
    a, b = (tomllib.loads(lab_path(n).read_text()) for n in ("unc-lab", "unc-lab-receiver-b"))
    load_lab_config(lab_path("unc-lab-receiver-b"))  # and it is a valid lab
    assert a["receiver"]["serial"] != b["receiver"]["serial"]
    assert not np.allclose(a["receiver"]["coil_matrix"], b["receiver"]["coil_matrix"])
    for key in set(a) | set(b):
        if key not in ("receiver", "name", "description"):
            assert a.get(key) == b.get(key), f"[{key}] differs: keep unc-lab-receiver-b.toml in step with unc-lab.toml"


def test_study_positions_lie_in_the_volume(lab):
    p = st.study_positions(lab, per_axis=2)
    lo, hi = (np.asarray(lab.config["volume"][k]) for k in ("min_m", "max_m"))
    assert p.shape == (9, 3) and np.all((p >= lo) & (p <= hi))
    assert st.study_positions(lab, per_axis=1).shape == (1, 3)


def test_explained_fraction_separates_signal_from_noise():
    rng = np.random.default_rng(0)
    x = np.concatenate([np.ones((400, 1)), rng.normal(size=(400, 5))], axis=1)
    signal = x @ rng.normal(size=(6, 3))
    r2, left = st.explained_fraction(x, signal + 0.01 * rng.normal(size=signal.shape), rng)
    assert r2 > 0.999 and left < 0.03
    r2_noise, _ = st.explained_fraction(x, rng.normal(size=(400, 3)), rng)
    assert r2_noise < 0.05  # held-out folds: fitting noise explains nothing


def test_coil_imperfection_makes_error_depend_on_orientation(lab):
    """Imperfect receiver: most of the error at a fixed point varies with orientation and the
    features explain it; perfect receiver (C = I): little varies, the same sweep is flat."""
    p = st.study_positions(lab, per_axis=1)
    imperfect = st.fixed_position_study(lab, p, ANGLES, seed=1)[0].stats
    perfect_lab = lab.with_receiver(Receiver("PERFECT", np.eye(3), lab.receiver.field_noise))
    perfect = st.fixed_position_study(perfect_lab, p, ANGLES, seed=1)[0].stats
    assert imperfect["orientation_explained_by_orientation"] > 0.95
    assert imperfect["position_explained_by_orientation"] > 0.9
    assert imperfect["orientation_left_by_3d_deg"] > 1.0
    assert imperfect["orientation_orientation_dependent_share"] > 0.5 > perfect["orientation_orientation_dependent_share"]
    assert perfect["orientation_left_by_3d_deg"] < 0.2 * imperfect["orientation_left_by_3d_deg"]
    assert perfect["position_left_by_3d_mm"] < 0.2 * imperfect["position_left_by_3d_mm"]


def _check_targets(rows, orientation_vs_lut, orientation_vs_raw, position_vs_lut):
    rows = {r["method"]: r for r in rows}
    for m in ("orientation-lut", "orientation-poly"):
        assert rows[m]["orientation_vs_reference"] <= orientation_vs_lut
        assert rows[m]["orientation_vs_uncorrected"] <= orientation_vs_raw
        assert rows[m]["position_vs_reference"] <= position_vs_lut
        assert rows[m]["worse_orientation"] <= rows["lut"]["worse_orientation"]
        assert rows[m]["worse_position"] <= rows["lut"]["worse_position"]


@pytest.mark.slow
def test_compare_methods_small_budget(lab):
    """2500 samples: already well ahead of the 3D table (the full targets need the paper's budget)."""
    train, test = st.random_samples(lab, 2500, seed=11), st.random_samples(lab, 400, seed=12)
    _check_targets(st.compare_methods(train, test, ["orientation-lut", "orientation-poly"]), 0.65, 0.3, 0.6)


@pytest.mark.slow
def test_orientation_methods_meet_their_targets_with_the_papers_budget(lab):
    """Against the 3D table and no correction, on independent UNC-lab data with 12801 training samples."""
    train, test = st.random_samples(lab, st.PAPER_SAMPLES, seed=13), st.random_samples(lab, 800, seed=14)
    _check_targets(st.compare_methods(train, test, ["orientation-lut", "orientation-poly"]), 0.5, 0.25, 0.6)


def test_budget_curve_rows_and_matching(lab):
    train, test = st.random_samples(lab, 800, seed=21), st.random_samples(lab, 200, seed=22)
    rows = st.budget_curve(train, test, [400, 800], ["lut", "orientation-poly"])
    assert [(r["samples"], r["method"]) for r in rows] == [(400, "lut"), (400, "orientation-poly"),
                                                           (800, "lut"), (800, "orientation-poly")]
    lut_800 = rows[2]["orientation_deg"]
    assert st.samples_to_match(rows, "orientation-poly", lut_800) == 400
    assert st.samples_to_match(rows, "lut", 0.0) is None
    with pytest.raises(ValueError, match="exceeds"):
        st.budget_curve(train, test, [5000], ["lut"])


def test_collected_samples_sources(lab):
    operator = st.collected_samples(lab, 60, seed=41, source="operator")
    still = st.collected_samples(lab, 60, seed=41, source="still")
    assert len(operator) == len(still) == 60
    assert still.quiet_mask().all()  # still samples have only reading noise
    assert not np.allclose(operator.truth_position_m, still.truth_position_m)
    with pytest.raises(ValueError, match="sample source"):
        st.collected_samples(lab, 10, seed=1, source="replay")
