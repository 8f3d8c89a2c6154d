"""The orientation split: test orientations at least 40 deg from every training one, side by side
with the random split, in compare and in the sample budget."""
import pytest

from arreg.app.commands import orientation as command
from arreg.app.studies import orientation_dependence as st
from arreg.app.studies import orientation_results as runs
from arreg.calib import rotations as rot
from arreg.tracking.resources import lab_path
from arreg.tracking.sim.lab import Lab


@pytest.fixture(scope="module")
def lab():
    return Lab.from_toml(lab_path("unc-lab"))


def _min_gap_deg(a_wxyz, b_wxyz) -> float:
    return float(rot.angle_between_deg(a_wxyz[:, None], b_wxyz[None]).min())


@pytest.mark.parametrize("source", ["operator", "still"])
def test_every_test_orientation_is_40_deg_from_every_training_one(lab, source):
    train_r, test_r = runs.split_regions("orientation")
    train = st.collected_samples(lab, 300, 1, source, train_r)
    test = st.collected_samples(lab, 300, 2, source, test_r)
    # the samples a model is built from and scored on: those within the paper's noise cut-offs
    train, test = (s.subset(s.quiet_mask()) for s in (train, test))
    assert len(train) > 200 and len(test) > 200
    assert _min_gap_deg(test.truth_quat_wxyz, train.truth_quat_wxyz) >= 40.0 - 0.05  # hand tremor ~0.01 deg
    free = st.collected_samples(lab, 300, 2, source)
    assert _min_gap_deg(free.truth_quat_wxyz, train.truth_quat_wxyz) < 5.0  # the random split has no gap


def test_split_regions():
    assert runs.split_regions("random") == (None, None)
    train, test = runs.split_regions("orientation", "0,0,90:30")
    assert str(train) == "0,0,90:30" and str(test) == "!0,0,90:70"
    with pytest.raises(ValueError, match="split must be"):
        runs.split_regions("spatial")
    with pytest.raises(ValueError, match="ball"):
        runs.split_regions("orientation", "!level:30")
    # the command offers the same names and default without importing numpy
    assert command.SPLIT_CHOICES == runs.SPLITS and command.DEFAULT_TRAIN_REGION == runs.DEFAULT_TRAIN_REGION


def test_compare_both_splits_on_one_lut_reference_each(lab):
    seen = []
    result = runs.compare_splits(lab, lab, 500, 200, ["orientation-poly"], seed=3, source="still",
                                 on_split=seen.append)
    assert seen == ["random", "orientation"]
    doc = result.to_json()["splits"]
    assert doc["random"]["train_region"] is None and doc["random"]["split"] == "random"
    assert doc["orientation"]["train_region"]["region"] == "level:70"
    assert doc["orientation"]["test_region"] == {"region": "!level:110", "center_roll_pitch_yaw_deg": [0.0, 0.0, 0.0],
                                                 "radius_deg": 110.0, "outside": True}
    for c in doc.values():
        assert [r["method"] for r in c["methods"]] == ["lut", "orientation-poly"]
        assert c["methods"][0]["position_vs_reference"] == 1.0 and c["methods"][0]["orientation_vs_reference"] == 1.0
        assert len({r["evaluated"] for r in c["methods"]}) == 1  # one common test set per split


def test_budget_on_the_orientation_split_compares_with_lut_on_the_same_samples(lab, tmp_path):
    result = runs.sample_budget(lab, [200, 400], 150, ["lut", "orientation-poly"], seed=0, source="still",
                                split="orientation")
    doc = result.to_json()
    assert doc["split"] == "orientation" and doc["test_region"]["region"] == "!level:110"
    assert all("reference_position_mm" in r for r in result.rows)
    ref_row = next(r for r in result.rows if r["method"] == "lut" and r["samples"] == 400)
    assert ref_row["reference_position_mm"] == pytest.approx(ref_row["same_position_mm"])
    small = next(r for r in result.rows if r["method"] == "orientation-poly" and r["samples"] == 200)
    assert small["same_samples_evaluated"] <= small["evaluated"]
    assert set(doc["samples_to_beat_lut_in_both"]["by_method"]) == {"lut", "orientation-poly"}
    assert doc["samples_to_beat_lut_in_both"]["by_method"]["lut"] in (200, 400)
    written = result.save(tmp_path)
    assert written[1].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
