"""The restricted-orientation trade-off on a small simulated budget."""
import pytest

from arreg.app.studies.restricted_orientations import restricted_tradeoff
from arreg.tracking.resources import lab_path
from arreg.tracking.sim.lab import Lab


@pytest.fixture(scope="module")
def result():
    return restricted_tradeoff(Lab.from_toml(lab_path("unc-lab")), 1000, 400, seed=0, methods=["orientation-poly"])


@pytest.fixture(scope="module")
def rows(result):
    return result.rows


def _row(rows, train, test):
    return next(r for r in rows if r["train"] == train and r["test"] == test)


def test_restricted_table_wins_at_its_orientations(rows):
    """The paper's prediction: the hmd-built model is better on hmd poses, the general one elsewhere."""
    assert len(rows) == 4
    on_hmd, on_human = _row(rows, "hmd", "hmd"), _row(rows, "human", "human")
    assert on_hmd["orientation_deg"] < 0.6 * _row(rows, "human", "hmd")["orientation_deg"]
    assert on_hmd["orientation_bias_deg"] < 0.5 * _row(rows, "human", "hmd")["orientation_bias_deg"]
    assert on_human["orientation_deg"] < 0.6 * _row(rows, "hmd", "human")["orientation_deg"]
    for r in rows:  # corrections still help everywhere, and both rows of a test profile share samples
        assert r["orientation_deg"] < r["orientation_before_deg"] and r["position_mm"] < r["position_before_mm"]
        assert r["evaluated"] == _row(rows, "human", r["test"])["evaluated"] > 30


def test_result_json_names_its_settings(result):
    doc = result.to_json()
    assert {k: doc[k] for k in ("lab", "train_samples", "test_samples", "seed")} == \
        {"lab": "unc-lab", "train_samples": 1000, "test_samples": 400, "seed": 0}
    assert doc["rows"] is result.rows
