"""``arreg lut build|apply|evaluate`` through the command line, the orientation-aware methods and a model
applied to another receiver included."""
import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.app.cli import main
from arreg.app.studies import orientation_dependence as st
from arreg.calib.correction import load_model
from arreg.calib.correction.synthetic import make_samples
from arreg.calib.readings_csv import read_readings, write_readings
from arreg.tracking.resources import lab_path
from arreg.tracking.sim.lab import Lab
from tests.app.correction.conftest import write_samples_csv
from .parse_errors import parse_error


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("lut")
    write_samples_csv(d / "train.csv", make_samples(2500, seed=1, radius_m=0.5))
    write_samples_csv(d / "test.csv", make_samples(300, seed=2, radius_m=0.45))
    assert main(["lut", "build", str(d / "train.csv"), "-o", str(d / "t.npz")]) == 0
    return d


def test_build_records_parameters_and_provenance(files):
    m = load_model(files / "t.npz")
    assert m.method == "lut" and m.metadata["receiver_serial"] == "RX-1"
    assert m.metadata["params"]["resolution"] == 0.05 and m.metadata["error_frame"] == "world"
    assert len(m.metadata["input_sha256"]) == 64 and m.metadata["samples_used"] == 2500


def test_apply_corrects_tracker_rows_only(files):
    assert main(["lut", "apply", str(files / "t.npz"), str(files / "test.csv"), "-o", str(files / "out.csv")]) == 0
    src, out = read_readings(files / "test.csv"), read_readings(files / "out.csv")
    np.testing.assert_array_equal(out.sample, src.sample)
    truth = src.source == "truth"
    assert_allclose(out.position_m[truth], src.position_m[truth])
    moved = np.linalg.norm(out.position_m[~truth] - src.position_m[~truth], axis=1)
    assert moved.mean() > 0.005


def test_evaluate_json(files, capsys):
    capsys.readouterr()
    assert main(["lut", "evaluate", str(files / "t.npz"), str(files / "test.csv"), "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["position_mm"]["after"]["mean"] < 0.3 * r["position_mm"]["before"]["mean"]
    assert set(r["orientation_deg"]["after"]) == {"mean", "median", "p95", "max"}
    assert r["inside"] + r["outside"] == 300 and r["evaluated"] == r["inside"]


@pytest.mark.parametrize("method", ["polynomial", "rbf-thin-plate"])
def test_baselines_behind_the_same_commands(files, capsys, method):
    out = files / f"{method}.npz"
    assert main(["lut", "build", str(files / "train.csv"), "-o", str(out), "--method", method]) == 0
    capsys.readouterr()
    assert main(["lut", "evaluate", str(out), str(files / "test.csv"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["method"] == method


def test_bad_input_is_one_line_error_and_nothing_written(files, tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("sample,source,x,y,z,qw,qx,qy,qz\n1,tracker,0,0,0,2,0,0,0\n")
    out = tmp_path / "never.npz"
    assert main(["lut", "build", str(bad), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("arreg: error:") and "line 2" in err and err.count("\n") == 1
    assert not out.exists()
    assert main(["lut", "evaluate", str(files / "test.csv"), str(files / "test.csv")]) == 2
    assert "not a correction model file" in capsys.readouterr().err


def test_receiver_mismatch_warns(files, tmp_path, capsys):
    other = tmp_path / "other.csv"
    write_samples_csv(other, make_samples(50, seed=5, radius_m=0.4), serial="RX-2")
    capsys.readouterr()
    assert main(["lut", "apply", str(files / "t.npz"), str(other), "-o", str(tmp_path / "o.csv")]) == 0
    assert "receiver_serial RX-2 but the model was built for RX-1" in capsys.readouterr().err


def test_lut_commands_build_apply_and_warn_on_another_receiver(tmp_path, capsys):
    """The orientation-aware methods through ``arreg lut build|apply``; applying to another receiver's data warns."""
    lab = Lab.from_toml(lab_path("unc-lab"))
    other = Lab.from_toml(lab_path("unc-lab-receiver-b"))
    for name, source, seed in (("train", lab, 31), ("other", other, 32)):
        readings = st.still_readings(source, *st.random_poses(source, 600, seed), seed)
        write_readings(tmp_path / f"{name}.csv", readings, [f"receiver_serial: {source.receiver_serial}"])
    model = tmp_path / "m.npz"
    assert main(["lut", "build", str(tmp_path / "train.csv"), "-o", str(model), "--method", "orientation-poly"]) == 0
    assert main(["lut", "apply", str(model), str(tmp_path / "other.csv"), "-o", str(tmp_path / "out.csv")]) == 0
    err = capsys.readouterr().err
    assert "receiver_serial UNC-RX-0522" in err and "UNC-RX-0417" in err
    assert (tmp_path / "out.csv").exists()


@pytest.mark.parametrize("argv, message", [
    (["lut", "build", "none.csv", "-o", "m.npz", "--sigma", "0"], "argument --sigma: must be > 0, got 0"),
    (["lut", "build", "none.csv", "-o", "m.npz", "--cutoff", "-1"], "argument --cutoff: must be > 0"),
    (["lut", "build", "none.csv", "-o", "m.npz", "--resolution", "1e-9"], "argument --resolution: must be >= 0.01"),
    (["lut", "build", "none.csv", "-o", "m.npz", "--resolution", "nan"], "argument --resolution: must be a finite number"),
    (["lut", "build", "none.csv", "-o", "m.npz", "--min-samples", "0"], "argument --min-samples: must be >= 1"),
    (["lut", "build", "none.csv", "-o", "m.npz", "--degree", "99"], "argument --degree: must be <= 6"),
    (["lut", "build", "none.csv", "-o", "m.npz", "--max-noise-ori", "-0.1"], "argument --max-noise-ori: must be > 0"),
    (["lut", "volume", "none.npz", "-o", "v.nrrd", "--spacing-mm", "0"], "argument --spacing-mm: must be > 0"),
])
def test_numeric_options_are_bounded_at_parse_time(argv, message, capsys):
    """Issue 16 part 2: a count or number out of range is refused by argparse, naming the option,
    before any input is read (the inputs named here do not exist)."""
    assert message in parse_error(argv, capsys)
