"""``arreg orientation study|compare|budget``: JSON, files written, bad input."""
import json

import pytest

from arreg.app.cli import main


def test_cli_study_json_and_plots(tmp_path, capsys):
    rc = main(["orientation", "study", "--per-axis", "1", "--az-step", "30", "--el-step", "30",
               "--rolls", "0,30", "--json", "--out", str(tmp_path)])
    assert rc == 0
    data = json.loads(capsys.readouterr().out)
    assert data["receiver_serial"] == "UNC-RX-0417" and len(data["positions"]) == 1
    assert data["positions"][0]["orientations"] == 120
    assert json.loads((tmp_path / "study.json").read_text()) == data
    for name in ("orientation_map_0.png", "error_vs_angles.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_compare_both_splits_side_by_side(capsys):
    argv = ["orientation", "compare", "--train", "400", "--test", "150", "--source", "still", "--methods",
            "orientation-poly", "--seed", "2"]
    assert main([*argv, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert list(data["splits"]) == ["random", "orientation"]
    assert data["splits"]["orientation"]["test_region"]["region"] == "!level:110"
    assert main([*argv, "--split", "orientation", "--train-region", "0,0,90:60"]) == 0
    out = capsys.readouterr().out
    assert "orientation split: trained within 60 deg of 0,0,90, tested at 100 deg or more" in out
    assert "random split" not in out and out.count("orientation-poly") == 1


@pytest.mark.parametrize("argv, message", [
    (["orientation", "compare", "--train-region", "!level:30"], "not a complement"),
    (["orientation", "budget", "--train-region", "level:150"], "radius must be below 140 deg"),
    (["orientation", "budget", "--split", "both"], "invalid choice"),
])
def test_cli_bad_split_options_are_refused_while_parsing(argv, message, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    assert exit_.value.code == 2 and message in capsys.readouterr().err


@pytest.mark.parametrize("argv, message", [
    (["orientation", "compare", "--methods", "lut,nope"], "unknown method"),
    (["orientation", "study", "--lab", "no-such-lab"], "no such lab"),
])
def test_cli_bad_input_is_one_line_error(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("arreg: error:") and message in err and "\n" not in err


def test_cli_bad_numbers_are_refused_while_parsing(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["orientation", "budget", "--budgets", "1k"])
    assert exit_.value.code == 2
    assert "argument --budgets: expected comma-separated sample counts" in capsys.readouterr().err
