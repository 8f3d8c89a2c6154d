"""build_report on a small real calibration run plus a fake pipeline output."""
from __future__ import annotations

import json
import re

import pytest
from numpy.testing import assert_allclose

from arreg.calib.correction import load_model
from arreg.calib.errors import InputError
from arreg.calib.metrics import orientation_error_deg, position_error_m
from arreg.calib.readings_csv import read_readings
from arreg.calib.samples import summarize_samples
from arreg.app.report.build import build_report
from arreg.app.report.calibration import concat
from arreg.app.report.layout import TEST_SETS
from arreg.app.report.metrics import SCHEMA, get
from tests.app.report.conftest import TRUST_PARTS


def _strict(path):
    def no_constants(name):
        raise AssertionError(f"non-standard JSON constant {name}")
    return json.loads(path.read_text(), parse_constant=no_constants)


@pytest.mark.slow
def test_full_report_numbers_and_self_contained_page(run_copy, fake_pipeline):
    summary = fake_pipeline(run_copy)
    printed = "\n".join(build_report(run_copy.root).lines())  # the summary `arreg report` prints
    m = _strict(run_copy.metrics_json)
    assert m["schema"] == SCHEMA
    # Held-out = pooled test sets, quiet, inside the LUT; recompute the paper's numbers by hand.
    lut = load_model(run_copy.model("lut"))
    pooled = concat([summarize_samples(read_readings(run_copy.test_set(n))) for n in TEST_SETS])
    s = pooled.subset(pooled.quiet_mask())
    s = s.subset(lut.inside(s.tracker_position_m))
    p, q = lut.correct(s.tracker_position_m, s.tracker_quat_wxyz)
    before = 1000 * position_error_m(s.tracker_position_m, s.truth_position_m)
    after = 1000 * position_error_m(p, s.truth_position_m)
    ori_after = orientation_error_deg(q, s.truth_quat_wxyz)
    assert m["calibration"]["evaluated"] == len(s) > 50
    assert_allclose(get(m, "calibration.position_mm.before.mean"), before.mean(), rtol=1e-9)
    assert_allclose(get(m, "calibration.position_mm.after.max"), after.max(), rtol=1e-9)
    assert_allclose(get(m, "calibration.orientation_deg.after.mean"), ori_after.mean(), rtol=1e-9)
    for when in ("before", "after"):
        for stat in ("mean", "max"):
            assert isinstance(get(m, f"calibration.orientation_deg.{when}.{stat}"), float)
    assert_allclose(get(m, "calibration.reduction_percent.position"), 100 * (1 - after.mean() / before.mean()))
    # Every method on the same samples.
    assert set(m["methods"]) == {"lut", "polynomial"}
    assert {v["evaluated"] for v in m["methods"].values()} == {len(s)}
    assert m["methods"]["lut"]["position_mm"] == m["calibration"]["position_mm"]
    for name, v in summary["variants"].items():
        assert m["registration"][name]["pixels"] == v["pixels"]
    assert m["targets"]["lut+vision_median_px"]["met"] is True
    assert m["targets"]["lut_between_raw_and_lut+vision"]["value"] is True
    assert m["pipeline"]["realtime_ratio"] == pytest.approx(50 / 30)
    assert set(m["missing"]) == {"orientation", "loop", "intrinsics", "head_camera", *TRUST_PARTS}
    inputs = {f["path"] for f in m["provenance"]["inputs"]}
    assert {"collection/samples.csv", "correction/lut.npz", "pipeline/registration.json"} <= inputs
    assert all(re.fullmatch(r"[0-9a-f]{64}", f["sha256"]) for f in m["provenance"]["inputs"])
    page = run_copy.report_html.read_text()
    for anchor in ("targets", "data", "correction", "methods", "loop", "camera", "registration", "provenance"):
        assert f'<section id="{anchor}">' in page
    # 6 calibration figures + histogram + time series + 1 still, all inline.
    assert page.count("data:image/png;base64,") == 9
    assert not re.search(r'(src|href)="(?!data:|#)', page)
    assert "Not available: no loop/loop.json" in page
    assert "78.6" in page and "6.1" in page  # the paper's numbers beside ours
    assert m["pipeline"]["faults"] == summary["faults"]
    assert "31 frames in, 29 clean" in page
    assert "<td>no_landmarks</td><td>1</td><td>3</td>" in page and "<td>dropout</td><td>1</td><td>30</td>" in page
    assert "<td>tracker › duplicate timestamps</td><td>2</td>" in page
    assert "pipeline faults: 31 frames in, 29 clean; flagged: dropout 1, no_landmarks 1" in printed


@pytest.mark.slow
def test_runs_without_fault_marking_still_report(run_copy, fake_pipeline):
    summary = fake_pipeline(run_copy)
    del summary["faults"]
    run_copy.registration_json.write_text(json.dumps(summary))
    lines = run_copy.registration_frames_csv.read_text().splitlines()
    run_copy.registration_frames_csv.write_text("\n".join(line.rsplit(",", 1)[0] for line in lines) + "\n")
    page = build_report(run_copy.root).html_path.read_text()
    assert "no faults in registration.json" in page


def test_missing_pipeline_is_said_not_crashed(run_copy):
    report = build_report(run_copy.root)
    assert "registration" in report.metrics["missing"]
    assert "registration" not in report.metrics
    assert "the see-through pipeline has not run" in report.html_path.read_text()
    assert "calibration" in report.metrics


def test_empty_run_directory_gives_a_report_of_missing_sections(tmp_path):
    report = build_report(tmp_path)
    assert set(report.metrics["missing"]) >= {"collection", "calibration", "registration"}
    assert report.metrics["targets"] == {}
    assert report.html_path.read_text().count("Not available") >= 6


@pytest.mark.parametrize("name, content, match", [
    ("registration.json", '{"variants": {"raw": ', "line 1: not valid JSON"),
    ("registration.json", '{"variants": {"raw": {"mm": {}}}}', "variants.raw: has no 'pixels'"),
    ("registration_frames.csv", "frame,t_s\n0,0\n", "line 1: missing column"),
])
def test_corrupt_pipeline_files_are_input_errors_and_write_nothing(run_copy, fake_pipeline, name, content, match):
    fake_pipeline(run_copy)
    (run_copy.pipeline / name).write_text(content)
    with pytest.raises(InputError, match=match):
        build_report(run_copy.root)
    assert not run_copy.report_html.exists() and not run_copy.metrics_json.exists()


def test_bad_number_in_frames_csv_names_line_and_column(run_copy, fake_pipeline):
    fake_pipeline(run_copy)
    lines = run_copy.registration_frames_csv.read_text().splitlines()
    lines[5] = lines[5].replace(",8,40,", ",8,forty,", 1)
    run_copy.registration_frames_csv.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError, match="line 6, column n_features_measured: not a number"):
        build_report(run_copy.root)


def test_corrupt_samples_csv_is_an_input_error(run_copy):
    with open(run_copy.samples_csv, "a") as f:
        f.write("12,tracker,0.1,nan,0,1,0,0,0\n")
    with pytest.raises(InputError, match="samples.csv"):
        build_report(run_copy.root)


def test_not_a_directory(tmp_path):
    with pytest.raises(InputError, match="not a run directory"):
        build_report(tmp_path / "nope")


@pytest.mark.slow
def test_loop_and_camera_results_are_shown_and_checked(run_copy, fake_pipeline, add_study, add_trust):
    fake_pipeline(run_copy)
    add_study(run_copy)
    add_trust(run_copy)
    run_copy.loop_json.parent.mkdir(parents=True)
    run_copy.loop_json.write_text(json.dumps({"procedure": "hand-eye", "errors_vs_truth": {
        "receiver2tip": {"position_mm": 0.8, "angle_deg": 0.05}}}))
    run_copy.intrinsics_json.parent.mkdir(parents=True)
    k = [[554.0, 0.0, 319.2], [0.0, 555.5, 240.7], [0.0, 0.0, 1.0]]
    run_copy.intrinsics_json.write_text(json.dumps({"K": k, "dist": [0.1, 0, 0, 0, 0], "std": {"fx": 1.5},
                                                    "rms_px": 0.2, "truth": {"camera": {"K": k}}}))
    run_copy.head_camera_json.write_text(json.dumps({"method": "tsai", "stations": 20,
                                                     "truth": {"rotation_error_deg": 0.25, "translation_error_mm": 3.5},
                                                     "closed_forms": {"tsai": {"rms_px": 0.4}}}))
    run_copy.demo_json.write_text(json.dumps({"config": {"seed": 7}}))
    report = build_report(run_copy.root)
    m = report.metrics
    assert m["missing"] == {}
    assert m["provenance"]["config"] == {"config": {"seed": 7}}
    assert m["loop"]["errors_vs_truth"]["receiver2tip"]["position_mm"] == 0.8
    assert m["targets"]["head_camera_rotation_error_deg"]["met"] is True
    assert m["targets"]["head_camera_translation_error_mm"]["met"] is False
    page = report.html_path.read_text()
    assert "<td>fx</td><td>554.000</td><td>1.500</td><td>554.000</td>" in page
    assert "errors vs truth › receiver2tip › position (mm)" in page
    # the one gap left: this small run built no orientation-aware model (the full demo does)
    assert [t.split(" (")[0] for t in re.findall(r"Not available: [^<]*", page)] == [
        "Not available: no orientation-aware model"]
