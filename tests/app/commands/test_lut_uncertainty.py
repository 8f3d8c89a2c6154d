"""``arreg lut apply --uncertainty``, ``lut evaluate``'s coverage report and ``lut build``'s bound summary."""
import json
import re

import numpy as np
import pytest

from arreg.app.cli import main
from arreg.calib.correction import build_model, load_model, save_model
from arreg.calib.correction.synthetic import make_samples
from arreg.calib.readings_csv import read_readings
from tests.app.correction.conftest import write_samples_csv


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("lut_bound")
    write_samples_csv(d / "train.csv", make_samples(1500, seed=1, radius_m=0.5))
    write_samples_csv(d / "test.csv", make_samples(300, seed=2, radius_m=0.45))
    assert main(["lut", "build", str(d / "train.csv"), "-o", str(d / "m.npz")]) == 0
    model = load_model(d / "m.npz")
    model.bound = None
    save_model(model, d / "nobound.npz")
    return d


def test_apply_adds_bound_columns_readable_by_the_reader(files, capsys):
    capsys.readouterr()
    out = files / "out.csv"
    assert main(["lut", "apply", str(files / "m.npz"), str(files / "test.csv"), "-o", str(out), "--uncertainty",
                 "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    header = [line for line in out.read_text().splitlines() if not line.startswith("#")][0]
    assert header.endswith(",pos_err95_m,ori_err95_rad")
    back = read_readings(out)
    tracker = back.source == "tracker"
    b, o = back.extra["pos_err95_m"], back.extra["ori_err95_rad"]
    assert np.isnan(b[~tracker]).all() and np.isnan(o[~tracker]).all()
    assert np.all(b[tracker] > 0) and np.all(o[tracker] > 0)
    model = load_model(files / "m.npz")
    src = read_readings(files / "test.csv").of_source("tracker")
    want_b, want_o = model.bound.predict(src.position_m, src.quat_wxyz)
    np.testing.assert_allclose(b[tracker], want_b, rtol=1e-12)
    np.testing.assert_allclose(o[tracker], want_o, rtol=1e-12)
    assert summary["uncertainty"]["pos_median_m"] == pytest.approx(np.median(want_b))
    # the bound covers the corrected position's actual error for most rows
    truth = read_readings(files / "test.csv").of_source("truth")
    err = np.linalg.norm(back.position_m[tracker] - truth.position_m, axis=1)
    assert 0.85 < np.mean(err <= b[tracker]) <= 1.0


def test_apply_without_uncertainty_keeps_nine_columns(files):
    out = files / "plain.csv"
    assert main(["lut", "apply", str(files / "m.npz"), str(files / "test.csv"), "-o", str(out)]) == 0
    assert read_readings(out).extra == {}
    assert "pos_err95_m" not in out.read_text()


def test_model_without_bound_refused_in_one_line(files, capsys):
    capsys.readouterr()
    out = files / "never.csv"
    code = main(["lut", "apply", str(files / "nobound.npz"), str(files / "test.csv"), "-o", str(out), "--uncertainty"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and not out.exists()
    assert len(err.splitlines()) == 1 and "nobound.npz" in err
    assert "no error bound; rebuild it with 'arreg lut build'" in err


def test_evaluate_reports_coverage_sharpness_spearman(files, capsys):
    capsys.readouterr()
    assert main(["lut", "evaluate", str(files / "m.npz"), str(files / "test.csv"), "--json"]) == 0
    b = json.loads(capsys.readouterr().out)["bound"]
    for q in ("position", "orientation"):
        assert 0.85 < b[q]["coverage"] <= 1.0
        assert 1.0 < b[q]["sharpness"] < 4.0
        assert -1 <= b[q]["spearman"] <= 1
    # the bound is promised for samples that pass the noise cut-offs: noisy ones are left out of its figures
    evaluated = json.loads(_evaluate_json(files, capsys))["evaluated"]
    assert b["samples"] + b["noisy_left_out"] == evaluated and b["samples"] > 0
    assert main(["lut", "evaluate", str(files / "m.npz"), str(files / "test.csv")]) == 0
    assert re.search(r"95 % bound over the \d+ quiet samples: coverage position", capsys.readouterr().out)
    assert main(["lut", "evaluate", str(files / "nobound.npz"), str(files / "test.csv")]) == 0
    assert "no error bound" in capsys.readouterr().out
    assert main(["lut", "evaluate", str(files / "nobound.npz"), str(files / "test.csv"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["bound"] is None


def test_build_prints_the_bound_cv_figures(files, capsys):
    capsys.readouterr()
    assert main(["lut", "build", str(files / "train.csv"), "-o", str(files / "m2.npz"), "--json"]) == 0
    meta = json.loads(capsys.readouterr().out)
    assert 0.9 < meta["bound"]["cv"]["pos_coverage"] < 1.0 and meta["bound"]["folds"] == 5
    assert main(["lut", "build", str(files / "train.csv"), "-o", str(files / "m3.npz")]) == 0
    assert "95 % error bound from 5-fold blocked CV" in capsys.readouterr().out


def test_reader_checks_the_bound_columns(files, tmp_path):
    from arreg.calib.errors import InputError

    out = tmp_path / "out.csv"
    assert main(["lut", "apply", str(files / "m.npz"), str(files / "test.csv"), "-o", str(out), "--uncertainty"]) == 0
    text = out.read_text().splitlines(keepends=True)
    first = next(i for i, line in enumerate(text) if line.startswith("100,tracker"))
    bad = text[:first] + [text[first].rsplit(",", 1)[0] + ",abc\n"] + text[first + 1:]
    (tmp_path / "bad.csv").write_text("".join(bad))
    with pytest.raises(InputError, match=f"line {first + 1}, field ori_err95_rad"):
        read_readings(tmp_path / "bad.csv")
    header = [i for i, line in enumerate(text) if line.startswith("sample,")][0]
    swapped = text[:header] + ["sample,source,x,y,z,qw,qx,qy,qz,ori_err95_rad\n"] + text[header + 1:]
    (tmp_path / "swapped.csv").write_text("".join(swapped))
    with pytest.raises(InputError, match="header must be"):
        read_readings(tmp_path / "swapped.csv")


def _evaluate_json(files, capsys) -> str:
    capsys.readouterr()
    assert main(["lut", "evaluate", str(files / "m.npz"), str(files / "test.csv"), "--json"]) == 0
    return capsys.readouterr().out
