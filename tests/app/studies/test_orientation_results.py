"""The orientation studies as the command runs them: sweeps, comparison, sample budget and their files."""
import json

import numpy as np
import pytest

from arreg.app.studies import orientation_results as runs
from arreg.tracking.resources import lab_path
from arreg.tracking.sim.lab import Lab


@pytest.fixture(scope="module")
def lab():
    return Lab.from_toml(lab_path("unc-lab"))


def test_sweeps_json_and_files(lab, tmp_path):
    result = runs.sweep_positions(lab, per_axis=1, az_step_deg=60, el_step_deg=60, rolls_deg=(0.0,), seed=2)
    assert result.orientations == 6 * 3 and len(result.studies) == 1
    doc = result.to_json()
    assert doc["lab"] == "unc-lab" and doc["receiver_serial"] == lab.receiver_serial
    assert doc["positions"][0]["orientations"] == result.orientations
    written = result.save(tmp_path)
    assert [p.name for p in written] == ["study.json", "orientation_map_0.png", "error_vs_angles.png"]
    assert json.loads((tmp_path / "study.json").read_text()) == doc


def test_comparison_flags_another_receiver(lab):
    other = Lab.from_toml(lab_path("unc-lab-receiver-b"))
    result = runs.compare_on_test_lab(lab, other, 600, 150, ["orientation-poly"], seed=1, source="still")
    doc = result.to_json()
    assert doc["receiver_mismatch"] and result.test_receiver == other.receiver_serial
    assert [r["method"] for r in doc["methods"]] == ["lut", "orientation-poly"]
    assert doc["train_lab"] == "unc-lab" and doc["test_lab"] == other.name and doc["train_samples"] == 600
    same = runs.compare_on_test_lab(lab, lab, 600, 150, ["orientation-poly"], seed=1, source="still")
    assert not same.receiver_mismatch


def test_budget_matches_against_the_table_at_the_paper_s_budget(lab, tmp_path):
    steps = []
    result = runs.sample_budget(lab, [400, 200, 400], 150, ["lut", "orientation-poly"], seed=0, source="still",
                                on_step=lambda: steps.append(1))
    assert result.budgets == [200, 400] and len(steps) == 4
    assert result.reference["method"] == "lut" and result.reference["samples"] == 400
    doc = result.to_json()
    match = doc["samples_to_match_lut_orientation"]
    assert match["lut_samples"] == 400 and match["by_method"]["lut"] in (200, 400)
    assert doc["paper_6d_samples"] == 26 * 12801
    written = result.save(tmp_path)
    assert [p.name for p in written] == ["budget.json", "sample_budget.png"]
    assert json.loads((tmp_path / "budget.json").read_text()) == json.loads(json.dumps(doc))
    without_lut = runs.sample_budget(lab, [200], 100, ["orientation-poly"], seed=0, source="still")
    assert without_lut.reference is None and without_lut.to_json()["samples_to_match_lut_orientation"]["by_method"] == {}
    assert np.isfinite([r["orientation_deg"] for r in result.rows]).all()
