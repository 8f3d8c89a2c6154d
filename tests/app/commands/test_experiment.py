"""``arreg experiment``: the JSON on stdout and the experiment names."""
import json

from arreg.app.cli import main


def test_cli_resolution_json(capsys):
    assert main(["experiment", "resolution", "--samples", "800", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["resolution"]["paper"]["position_mm_mean"] == 4.7


def test_experiment_names_are_the_library_s():
    from arreg.app.commands.experiment import EXPERIMENT_NAMES
    from arreg.app.studies.paper_experiments import EXPERIMENTS

    assert EXPERIMENT_NAMES == tuple(EXPERIMENTS)
