import json

import numpy as np
import pytest

from arreg.app.cli import main
from arreg.app.collection import loop_study as study
from arreg.app.collection.paired import PairedSamples
from arreg.calib.auxiliary import AuxiliaryTransforms
from arreg.calib.importers.auxiliary_json import load_auxiliary
from arreg.tracking.resources import lab_path
from arreg.tracking.sim.lab import Lab


@pytest.fixture(scope="module")
def lab():
    return Lab.from_toml(lab_path("unc-lab"))


@pytest.fixture(scope="module")
def samples(lab):
    return PairedSamples.simulate(lab, 600, seed=2)


def test_hand_eye_on_simulated_lab_is_close_to_truth(lab, samples):
    true_aux = AuxiliaryTransforms(lab.faro.receiver2tip, lab.faro.base2transmitter)
    quiet = samples.subset(study.quiet(samples, true_aux))
    cal = study.calibrate_loop(quiet, "hand-eye", count=150)
    err = study.errors_vs_truth(cal, lab.faro)
    # Near the transmitter the lab's distortion is a few mm; the estimate must be that good.
    assert err["receiver2tip"]["position_mm"] < 10 and err["base2transmitter"]["position_mm"] < 10
    assert err["base2transmitter"]["angle_deg"] < 1.0
    check = study.loop_check(cal, quiet)
    assert check["used_within_tolerance"] > 0.95
    assert check["all_median_mm"] > 1000 * np.sqrt(np.mean(cal.residuals.translation_m ** 2)) * 0.5


def test_paper_procedure_needs_square(samples):
    with pytest.raises(ValueError, match="square-touch"):
        study.calibrate_loop(samples, "paper")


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


def test_recalibration_study_reports_both_passes(lab, samples):
    from arreg.calib.correction import build_model
    true_aux = AuxiliaryTransforms(lab.faro.receiver2tip, lab.faro.base2transmitter)
    quiet = samples.subset(study.quiet(samples, true_aux))
    effect = study.recalibration_study(quiet, lab.faro, lambda s: build_model("lut", s), 100, None, "auto")
    for name in ("first_pass", "recalibrated"):
        assert effect[name]["test_samples"] >= 10  # inside the sparse 300-sample table
        assert 0 < effect[name]["corrected_position_mm_mean"] < 40
        assert effect[name]["aux_errors"]["base2transmitter"]["position_mm"] < 15
    assert effect["aux_recalibrated"].receiver2tip.src == "receiver"
