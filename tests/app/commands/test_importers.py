"""``arreg import unc|ndi`` through the command line."""
import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.app.cli import main
from arreg.calib.importers.auxiliary_json import save_auxiliary
from arreg.calib.importers.unc import write_unc
from arreg.calib.readings_csv import read_readings
from tests.calib.importers.conftest import ndi_tsv, unc_session
from .parse_errors import parse_error


def test_cli_import_unc_and_bad_file_leaves_no_output(tmp_path, rng, capsys):
    aux, true_pos, _, data = unc_session(rng)
    write_unc(tmp_path / "s.dat", *data)
    save_auxiliary(tmp_path / "aux.json", aux)
    assert main(["import", "unc", str(tmp_path / "s.dat"), "--aux", str(tmp_path / "aux.json"),
                 "-o", str(tmp_path / "s.csv")]) == 0
    assert "wrote 4 samples (44 tracker, 12 truth rows)" in capsys.readouterr().out
    assert_allclose(read_readings(tmp_path / "s.csv").of_source("truth").position_m, np.repeat(true_pos, 3, axis=0),
                    atol=1e-12)
    (tmp_path / "bad.dat").write_bytes((tmp_path / "s.dat").read_bytes()[:-8])
    assert main(["import", "unc", str(tmp_path / "bad.dat"), "--aux", str(tmp_path / "aux.json"),
                 "-o", str(tmp_path / "bad.csv")]) == 2
    assert "truncated record" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["aux.json", "bad.dat", "s.csv", "s.dat"]


def test_cli_import_ndi(tmp_path, rng, capsys):
    path, _, t = ndi_tsv(tmp_path, rng)
    assert main(["import", "ndi", str(path), "--tracker-port", "2", "--truth-port", "1", "-o", str(tmp_path / "o.csv"),
                 "--json"]) == 0
    assert '"samples": 6' in capsys.readouterr().out
    assert_allclose(read_readings(tmp_path / "o.csv").of_source("tracker").position_m, t[:, 1] / 1000)


@pytest.mark.parametrize("argv, message", [
    (["import", "unc", "none.unc", "--aux", "a.json", "-o", "x.csv", "--tracker-readings", "0"], "argument --tracker-readings: must be >= 1"),
    (["import", "ndi", "none.tsv", "-o", "x.csv", "--truth-port", "-1"], "argument --truth-port: must be >= 1"),
    (["import", "ndi", "none.tsv", "-o", "x.csv", "--rows-per-sample", "0"], "argument --rows-per-sample: must be >= 1"),
])
def test_numeric_options_are_bounded_at_parse_time(argv, message, capsys):
    """Issue 16 part 2: a count or number out of range is refused by argparse, naming the option,
    before any input is read (the inputs named here do not exist)."""
    assert message in parse_error(argv, capsys)
