"""``arreg lut build --method auto``: what it says, what it stores, and that its choice holds on
an independent test set (the simulated UNC lab, and sparse samples of a field where an RBF wins)."""
import json

import numpy as np
import pytest

from arreg.app.cli import main
from arreg.calib.correction import build_model, load_model
from arreg.calib.correction.auto_select import MM_PER_DEG, sample_scores
from arreg.calib.correction.synthetic import bump_distortion_m, make_samples
from arreg.calib.readings_csv import write_readings
from arreg.calib.samples import summarize_samples
from arreg.tracking.resources import lab_path
from arreg.tracking.sim.lab import Lab
from arreg.tracking.sim.operator import collect_readings
from tests.app.correction.conftest import write_samples_csv


def test_help_names_auto_and_its_score(capsys):
    with pytest.raises(SystemExit):
        main(["lut", "build", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "auto" in text and "1 mm per degree" in text and "standard error" in text and "minutes" in text


def test_too_few_samples_is_a_one_line_error(tmp_path, capsys):
    write_samples_csv(tmp_path / "few.csv", make_samples(8, seed=1))
    assert main(["lut", "build", str(tmp_path / "few.csv"), "-o", str(tmp_path / "m.npz"), "--method", "auto",
                 "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("arreg: error:") and "at least 10 quiet samples" in err and err.count("\n") == 1
    assert not (tmp_path / "m.npz").exists()


@pytest.mark.slow
def test_auto_on_sparse_bumps_says_and_stores_the_rbf_choice(tmp_path, capsys):
    bumps = dict(radius_m=0.8, noise_pos_m=0.0002, noise_deg=0.01, position_distortion=bump_distortion_m)
    write_samples_csv(tmp_path / "train.csv", make_samples(400, seed=1, **bumps))
    out = tmp_path / "auto.npz"
    capsys.readouterr()
    assert main(["lut", "build", str(tmp_path / "train.csv"), "-o", str(out), "--method", "auto", "--quiet"]) == 0
    text = capsys.readouterr().out
    model = load_model(out)
    auto = model.metadata["auto"]
    assert model.method.startswith("rbf-") and auto["chosen_method"] == model.method
    assert model.metadata["params"]["smoothing"] == auto["chosen_params"]["smoothing"]
    assert f"auto: chose {auto['chosen']}" in text and "<- chosen" in text
    for c in auto["candidates"]:
        assert c["name"] in text and c["error"] is None and np.isfinite(c["score"]) and len(c["fold_scores"]) == 5
    assert auto["folds"] == 5 and auto["mm_per_deg"] == MM_PER_DEG and auto["default"].startswith("lut ")


def lab_samples(n, seed):
    return summarize_samples(collect_readings(Lab.from_toml(lab_path("unc-lab")), n, seed))


@pytest.mark.slow
def test_auto_on_unc_lab_is_no_worse_than_the_default_on_another_seed(tmp_path, capsys):
    readings = collect_readings(Lab.from_toml(lab_path("unc-lab")), 2000, 1)
    write_readings(tmp_path / "train.csv", readings, ["lab: unc-lab", "seed: 1", "receiver_serial: RX-1"])
    capsys.readouterr()
    assert main(["lut", "build", str(tmp_path / "train.csv"), "-o", str(tmp_path / "auto.npz"), "--method", "auto",
                 "--quiet", "--json"]) == 0
    auto = json.loads(capsys.readouterr().out)["auto"]
    chosen = load_model(tmp_path / "auto.npz")
    default = build_model("lut", summarize_samples(readings), bound=False)
    test = lab_samples(1000, 2)
    test = test.subset(test.quiet_mask())
    pos_c, ori_c = sample_scores(chosen, test)
    pos_d, ori_d = sample_scores(default, test)
    diff = (pos_c + MM_PER_DEG * ori_c) - (pos_d + MM_PER_DEG * ori_d)
    noise = 2 * diff.std(ddof=1) / np.sqrt(len(diff))
    assert diff.mean() <= noise, (auto["chosen"], auto["reason"], diff.mean(), noise)
    assert len(auto["candidates"]) >= 10
