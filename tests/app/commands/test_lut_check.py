"""``arreg lut check``: exit 0 valid, 3 recalibrate, 2 bad input; on the simulated lab and its cart variant."""
import json

import numpy as np
import pytest

from arreg.app.cli import main
from arreg.calib.correction import build_model, save_model
from arreg.calib.readings_csv import write_readings
from arreg.calib.samples import summarize_samples
from arreg.tracking.resources import lab_path
from arreg.tracking.sim.lab import Lab
from arreg.tracking.sim.operator import collect_readings


def _subset(readings, ids):
    return readings.subset(np.isin(readings.sample, ids))


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("lut_check")
    base, cart = Lab.from_toml(lab_path("unc-lab")), Lab.from_toml(lab_path("unc-lab-cart"))
    samples = summarize_samples(collect_readings(base, 3000, seed=0))
    save_model(build_model("lut", samples), d / "lut.npz")
    save_model(build_model("lut", samples, bound=False), d / "nobound.npz")
    write_readings(d / "fresh.csv", collect_readings(base, 30, seed=11))
    # the cart's side of the volume (x > 0.4 m): where a new cart is noticed first
    near = collect_readings(cart, 400, seed=12)
    s = summarize_samples(near)
    write_readings(d / "cart.csv", _subset(near, s.sample_id[s.tracker_position_m[:, 0] > 0.4][:30]))
    write_readings(d / "few.csv", _subset(collect_readings(base, 9, seed=13), np.arange(9)))
    return d


def test_unchanged_lab_is_valid(files, capsys):
    capsys.readouterr()
    assert main(["lut", "check", str(files / "lut.npz"), str(files / "fresh.csv")]) == 0
    out = capsys.readouterr().out
    assert out.startswith("valid: ") and "threshold" in out and "outside the table" in out
    used = int(out.split(": ", 1)[1].split(" readings")[0])
    # fewer readings than a 2 mm change needs to be caught 19 times in 20: the verdict says so
    assert ("readings catch a change of 2 mm" in out) == (used < 30)


def test_cart_lab_says_recalibrate_with_exit_3_and_where(files, capsys):
    capsys.readouterr()
    assert main(["lut", "check", str(files / "lut.npz"), str(files / "cart.csv"), "--json"]) == 3
    r = json.loads(capsys.readouterr().out)
    assert r["verdict"] == "recalibrate" and r["exit_code"] == 3 and r["reasons"]
    assert r["used"] + r["noisy"] + r["outside"] == r["samples"] == 30
    assert (r["mean_statistic"] > r["mean_threshold"] or r["exceedances"] >= r["exceedance_threshold"]
            or r["max_statistic"] > r["max_threshold"])
    region = r["moved_region"]
    assert region is not None and region["centroid_m"][0] > 0.4  # on the cart's side
    assert len(r["per_reading"]) == r["used"]


def test_fewer_than_10_readings_is_one_line_exit_2(files, capsys):
    capsys.readouterr()
    assert main(["lut", "check", str(files / "lut.npz"), str(files / "few.csv")]) == 2
    err = capsys.readouterr().err.strip()
    assert "few.csv" in err and "at least 10" in err and "\n" not in err


def test_model_without_a_bound_is_one_line_exit_2_naming_lut_build(files, capsys):
    capsys.readouterr()
    assert main(["lut", "check", str(files / "nobound.npz"), str(files / "fresh.csv")]) == 2
    err = capsys.readouterr().err.strip()
    assert "nobound.npz" in err and "arreg lut build" in err and "\n" not in err


def test_readings_outside_the_table_are_counted_not_used(files, capsys, tmp_path):
    from arreg.calib.readings_csv import read_readings

    fresh = read_readings(files / "fresh.csv")
    far = type(fresh)(fresh.sample + 1000, fresh.source, fresh.position_m + [0.0, 0.0, 3.0], fresh.quat_wxyz)
    write_readings(tmp_path / "mixed.csv", type(fresh).concatenate([fresh, _subset(far, np.arange(1000, 1005))]))
    capsys.readouterr()
    assert main(["lut", "check", str(files / "lut.npz"), str(files / "fresh.csv"), "--json"]) == 0
    before = json.loads(capsys.readouterr().out)
    assert main(["lut", "check", str(files / "lut.npz"), str(tmp_path / "mixed.csv"), "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["samples"] == 35 and r["outside"] == before["outside"] + 5
    assert r["used"] == before["used"] and r["mean_statistic"] == before["mean_statistic"]
