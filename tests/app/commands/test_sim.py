"""``arreg sim survey`` and ``arreg sim collect`` through the command line."""
import json

import numpy as np
import pytest

from arreg.app.cli import main
from arreg.calib.readings_csv import comment_fields, read_readings
from arreg.calib.samples import summarize_samples
from arreg.tracking.sim.hmd_profile import HmdProfile
from .parse_errors import parse_error


def test_sim_collect_hmd(tmp_path, capsys):
    hmd, human = tmp_path / "hmd.csv", tmp_path / "human.csv"
    assert main(["sim", "collect", "--samples", "40", "--seed", "3", "--orientations", "hmd", "-o", str(hmd),
                 "--quiet", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["orientations"] == "hmd"
    assert main(["sim", "collect", "--samples", "40", "--seed", "3", "-o", str(human), "--quiet"]) == 0
    assert "# orientations: hmd" in hmd.read_text() and "orientations" not in human.read_text()
    prof = HmdProfile.from_rig()
    r_hmd, r_human = read_readings(hmd), read_readings(human)
    truth = np.asarray(r_hmd.source) == "truth"
    assert prof.contains(r_hmd.quat_wxyz[truth]).mean() > 0.95
    assert prof.contains(r_human.quat_wxyz[np.asarray(r_human.source) == "truth"]).mean() < 0.5


def test_sim_collect_orientation_region_and_its_complement(tmp_path, capsys):
    from arreg.calib import rotations as rot
    from arreg.tracking.sim.orientation_region import OrientationRegion

    inside, outside = tmp_path / "in.csv", tmp_path / "out.csv"
    assert main(["sim", "collect", "--samples", "60", "--seed", "3", "--orientation-region", "level:70",
                 "-o", str(inside), "--quiet", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["orientation_region"] == "level:70"
    assert main(["sim", "collect", "--samples", "60", "--seed", "4", "--orientation-region", "!level:110",
                 "-o", str(outside), "--quiet"]) == 0
    assert "# orientation_region: !level:110" in outside.read_text()
    a, b = (summarize_samples(read_readings(p)) for p in (inside, outside))
    a, b = a.subset(a.quiet_mask()), b.subset(b.quiet_mask())
    assert OrientationRegion.parse("level:70.05").contains(a.truth_quat_wxyz).all()
    assert rot.angle_between_deg(a.truth_quat_wxyz[:, None], b.truth_quat_wxyz[None]).min() >= 39.95


@pytest.mark.parametrize("region, message", [
    ("up:10", "argument --orientation-region: centre 'up' is neither"),
    ("0,90,0:1", "arreg: error: --orientation-region: orientation region 0,90,0:1 holds too few"),
])
def test_sim_collect_bad_orientation_region(tmp_path, capsys, region, message):
    argv = ["sim", "collect", "--samples", "5", "--orientation-region", region, "-o", str(tmp_path / "x.csv"), "--quiet"]
    try:
        rc = main(argv)
    except SystemExit as exit_:
        rc = exit_.code
    assert rc == 2 and message in capsys.readouterr().err and not (tmp_path / "x.csv").exists()


def test_cli_collect_writes_a_valid_interchange_csv(tmp_path, capsys):
    out = tmp_path / "session.csv"
    assert main(["sim", "collect", "--lab", "unc-lab", "--samples", "40", "--seed", "2", "-o", str(out),
                 "--json", "--quiet"]) == 0
    summary = json.loads(capsys.readouterr().out)
    readings = read_readings(out)
    assert len(readings) == summary["rows"] == 40 * 14
    assert (readings.source == "tracker").sum() == 40 * 11
    fields = comment_fields(readings.comments)
    assert fields["seed"] == "2" and fields["receiver_serial"] == "UNC-RX-0417" and fields["lab"] == "unc-lab"
    assert "arreg" in readings.comments[0]
    assert len(summarize_samples(readings)) == 40


def test_cli_survey_json_and_bad_lab(tmp_path, capsys):
    assert main(["sim", "survey", "--lab", "outdoors", "--poses", "50", "--session", "0", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert "session" not in result
    assert result["ours"]["n"] == 50 and result["paper"]["mean_position_mm"] == 9.1
    assert len(result["orientation_sweep"]["error_deg"]) == len(result["orientation_sweep"]["elevations_deg"])
    bad = tmp_path / "bad.toml"
    bad.write_text('name = 3\n')
    assert main(["sim", "survey", "--lab", str(bad)]) == 2
    assert "bad.toml: key name: must be a string" in capsys.readouterr().err


def test_cli_collect_refuses_an_unwritable_output(tmp_path, capsys):
    assert main(["sim", "collect", "--samples", "2", "-o", str(tmp_path), "--quiet"]) == 2
    assert capsys.readouterr().err == f"arreg: error: {tmp_path}: is a folder; a file name is wanted here\n"
    assert list(tmp_path.iterdir()) == []  # nothing half-written left behind


def test_cli_survey_table_with_a_session(capsys):
    assert main(["sim", "survey", "--lab", "unc-lab", "--poses", "40", "--session", "150"]) == 0
    out = capsys.readouterr().out
    assert "paper test set" in out and "paper training set" in out and "collection session: 150 samples" in out
    assert main(["sim", "survey", "--lab", "outdoors", "--poses", "40", "--session", "60"]) == 0
    assert "(no paper reference)" in capsys.readouterr().out


@pytest.mark.parametrize("argv, message", [
    (["sim", "collect", "--samples", "99999999999999999999", "-o", "s.csv"], "argument --samples: must be <= 100000"),
    (["sim", "collect", "--samples", "0", "-o", "s.csv"], "argument --samples: must be >= 1, got 0"),
    (["sim", "collect", "--samples", "3", "--seed", "-1", "-o", "s.csv"], "argument --seed: must be >= 0"),
    (["sim", "survey", "--poses", "0"], "argument --poses: must be >= 1"),
    (["sim", "survey", "--session", "-1"], "argument --session: must be >= 0"),
])
def test_numeric_options_are_bounded_at_parse_time(argv, message, capsys):
    """Issue 16 part 2: a count or number out of range is refused by argparse, naming the option,
    before any input is read (the inputs named here do not exist)."""
    assert message in parse_error(argv, capsys)
