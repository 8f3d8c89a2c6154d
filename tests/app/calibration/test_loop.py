"""Loop calibration on simulated samples, judged against the simulator's truth."""
import numpy as np
import pytest

from arreg.app.calibration import loop as study
from arreg.app.collection.paired import PairedSamples
from arreg.calib.auxiliary import AuxiliaryTransforms
from arreg.calib.errors import InputError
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
    cal = study.solve_loop(quiet, "hand-eye", count=150)
    err = study.errors_vs_truth(cal, lab.faro)
    # Near the transmitter the lab's distortion is a few mm; the estimate must be that good.
    assert err["receiver2tip"]["position_mm"] < 10 and err["base2transmitter"]["position_mm"] < 10
    assert err["base2transmitter"]["angle_deg"] < 1.0
    check = study.loop_check(cal, quiet)
    assert check["used_within_tolerance"] > 0.95
    assert check["all_median_mm"] > 1000 * np.sqrt(np.mean(cal.residuals.translation_m ** 2)) * 0.5


def test_paper_procedure_needs_square(samples):
    with pytest.raises(ValueError, match="square-touch"):
        study.solve_loop(samples, "paper")


def test_recalibration_study_reports_both_passes(lab, samples):
    from arreg.calib.correction import build_model
    true_aux = AuxiliaryTransforms(lab.faro.receiver2tip, lab.faro.base2transmitter)
    quiet = samples.subset(study.quiet(samples, true_aux))
    effect = study.recalibration_study(quiet, lab.faro, lambda s: build_model("lut", s, bound=False), 100, None, "auto")
    for name in ("first_pass", "recalibrated"):
        assert effect[name]["test_samples"] >= 10  # inside the sparse 300-sample table
        assert 0 < effect[name]["corrected_position_mm_mean"] < 40
        assert effect[name]["aux_errors"]["base2transmitter"]["position_mm"] < 15
    assert effect["aux_recalibrated"].receiver2tip.src == "receiver"


def test_workflow_report_and_auxiliary_file(tmp_path):
    result = study.calibrate_loop(study.simulated_samples("unc-lab", 400, seed=0), count=100)
    report = result.to_json()
    assert report["poses_used"] == 100 and set(report["errors_vs_truth"]) == {"receiver2tip", "base2transmitter"}
    assert report["provenance"] == {"simulated": True, "lab": "unc-lab", "seed": 0, "samples": 400}
    assert report["quiet_samples"] <= report["samples"] and "recalibration" not in report
    result.save(tmp_path / "aux.json")
    aux = load_auxiliary(tmp_path / "aux.json")
    assert aux.receiver2tip.src == "receiver"
    np.testing.assert_allclose(aux.base2transmitter.as_matrix(), result.aux.base2transmitter.as_matrix(), atol=1e-12)


def test_workflow_paper_procedure_and_its_limits():
    source = study.simulated_samples("unc-lab", 300, seed=0)
    report = study.calibrate_loop(source, "paper").to_json()
    assert "frame2base" in report["errors_vs_truth"] and report["frame2base_rms_mm"] > 0
    real = study.LoopSamples(source.samples, None, {})
    with pytest.raises(ValueError, match="square touches"):
        study.calibrate_loop(real, "paper")
    with pytest.raises(ValueError, match="truth"):
        study.calibrate_loop(real, recalibrate=True)
    with pytest.raises(InputError, match="quiet samples"):
        study.calibrate_loop(study.LoopSamples(source.samples.subset(np.arange(2)), None, {}, "j.sqlite"))
