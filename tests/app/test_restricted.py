"""arreg restricted: the restricted-orientation trade-off on a small simulated budget."""
import json

import pytest

from arreg.app.cli import main
from arreg.app.studies.restricted_orientations import restricted_tradeoff
from arreg.tracking.resources import lab_path
from arreg.tracking.sim.lab import Lab


@pytest.fixture(scope="module")
def rows():
    return restricted_tradeoff(Lab.from_toml(lab_path("unc-lab")), 1000, 400, seed=0, methods=["orientation-poly"])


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


def test_cli_json_and_bad_methods(capsys):
    assert main(["restricted", "--train", "300", "--test", "60", "--methods", "lut", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert {(r["train"], r["test"]) for r in data["rows"]} == {(a, b) for a in ("human", "hmd") for b in ("human", "hmd")}
    assert main(["restricted", "--methods", "lut,nope"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("arreg: error: ") and "unknown or no method ['nope']" in err
