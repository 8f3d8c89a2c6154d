"""``arreg loop calibrate``: the JSON report, the auxiliary-transforms file, the printed table, bad arguments."""
import json

import pytest

from arreg.app.cli import main
from arreg.calib.importers.auxiliary_json import load_auxiliary
from .parse_errors import parse_error


def test_cli_writes_aux_usable_by_import_and_collect(tmp_path, capsys):
    out = tmp_path / "aux.json"
    assert main(["loop", "calibrate", "--lab", "unc-lab", "--samples", "400", "--count", "100", "-o", str(out),
                 "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["poses_used"] == 100 and set(report["errors_vs_truth"]) == {"receiver2tip", "base2transmitter"}
    aux = load_auxiliary(out)
    assert aux.receiver2tip.src == "receiver"
    assert main(["loop", "calibrate", "--lab", "unc-lab", "--samples", "300", "--procedure", "paper"]) == 0
    text = capsys.readouterr().out
    assert "frame2base" in text and "error vs truth" in text and "square touch" in text


def test_cli_needs_a_source(capsys):
    assert main(["loop", "calibrate"]) == 2
    assert "give a JOURNAL" in capsys.readouterr().err


def test_procedures_are_the_library_s():
    from arreg.app.commands.loop import PROCEDURES
    from arreg.calib.loop_calibration import PROCEDURES as LIBRARY

    assert PROCEDURES == LIBRARY


@pytest.mark.parametrize("argv, message", [
    (["loop", "calibrate", "none.sqlite", "--count", "2"], "argument --count: must be >= 3, got 2"),
    (["loop", "calibrate", "--lab", "unc-lab", "--samples", "0"], "argument --samples: must be >= 1"),
    (["loop", "calibrate", "--lab", "unc-lab", "--samples", "99999999999999999999"], "argument --samples: must be <= 100000"),
    (["loop", "calibrate", "none.sqlite", "--max-distance", "0"], "argument --max-distance: must be > 0"),
    (["loop", "calibrate", "none.sqlite", "--square", "nan"], "argument --square: must be a finite number"),
])
def test_numeric_options_are_bounded_at_parse_time(argv, message, capsys):
    """Issue 16 part 2: a count or number out of range is refused by argparse, naming the option,
    before any input is read (the inputs named here do not exist)."""
    assert message in parse_error(argv, capsys)
