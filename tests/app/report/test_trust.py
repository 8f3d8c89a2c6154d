"""The report's Trust section, from the demo's trust step on a small real run (coverage, drift
check, volume) and a fake distortion-flag run; and what it says when its files are absent."""
from __future__ import annotations

import json

import numpy as np
import pytest

from arreg.app.pipeline.frames_csv import REQUIRED, read_frames
from arreg.app.report.build import build_report
from arreg.app.report.targets import MEASURES
from arreg.calib.correction import load_model
from arreg.calib.correction.drift_check import MIN_READINGS
from tests.app.report.conftest import TRUST_PARTS

TRUST_TARGETS = ("bound_coverage_position_percent", "bound_coverage_orientation_percent", "bound_sharpness_position",
                 "bound_spearman_position", "drift_check_flags_cart_lab", "drift_check_passes_unchanged_lab",
                 "distortion_flag_sensitivity_percent", "distortion_flag_specificity_percent",
                 "distortion_flag_frames_late_max")


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_trust_section_numbers_figures_and_targets(run_copy, add_trust):
    add_trust(run_copy)
    report = build_report(run_copy.root)
    m = report.metrics
    assert not set(TRUST_PARTS) & set(m["missing"])
    t = m["trust"]
    # coverage: the pooled numbers are those of the per-reading points the plot shows, and each
    # set's are lut evaluate's (the point count is the quiet samples its bound figures count)
    cov = json.loads(run_copy.coverage_json.read_text())
    r = cov["readings"]
    pooled = t["coverage"]["pooled"]["position"]
    assert pooled["readings"] == len(r["pos_bound_mm"]) == sum(s["bound"]["samples"] for s in cov["sets"].values())
    assert pooled["coverage"] == pytest.approx(np.mean(np.array(r["pos_residual_mm"]) <= np.array(r["pos_bound_mm"])))
    n = {name: s["bound"]["samples"] for name, s in cov["sets"].items()}
    weighted = sum(n[k] * t["coverage"]["sets"][k]["position"]["coverage"] for k in n) / sum(n.values())
    assert pooled["coverage"] == pytest.approx(weighted)
    assert 0 < pooled["median_bound_mm"] < 100
    # drift check: both labs checked on >= 10 readings, the verdict is what the statistics say
    for lab, expected in (("unc-lab", "valid"), ("unc-lab-cart", "recalibrate")):
        d = t["drift"][lab]
        assert d["expected"] == expected and d["used"] >= MIN_READINGS
        fired = (d["mean_statistic"] > d["mean_threshold"] or d["exceedances"] >= d["exceedance_threshold"]
                 or d["max_statistic"] > d["max_threshold"])
        assert d["verdict"] == ("recalibrate" if fired else "valid")
    # volume: regions nest
    litres = [reg["litres"] for reg in t["volume"]["regions"]]
    assert [reg["threshold_m"] for reg in t["volume"]["regions"]] == [0.001, 0.002, 0.005] and litres == sorted(litres)
    # the flag run: its record, and the targets judged on it
    flag = t["distortion_flag"]
    assert flag["lab"] == "unc-lab-cart-arrives" and flag["n_frames"] == 40
    targets = m["targets"]
    assert set(TRUST_TARGETS) <= set(targets) and set(TRUST_TARGETS) <= set(MEASURES)
    assert targets["bound_coverage_position_percent"]["value"] == pytest.approx(100 * pooled["coverage"])
    assert targets["bound_coverage_position_percent"]["met"] is (93 <= 100 * pooled["coverage"] <= 97)
    assert targets["drift_check_passes_unchanged_lab"]["value"] == t["drift"]["unc-lab"]["verdict"]
    assert targets["drift_check_flags_cart_lab"]["met"] is (t["drift"]["unc-lab-cart"]["verdict"] == "recalibrate")
    assert targets["distortion_flag_sensitivity_percent"]["value"] == pytest.approx(100 * flag["truth"]["sensitivity"])
    assert targets["distortion_flag_frames_late_max"]["value"] == flag["truth"]["frames_late_max"]
    # the page: the section, its figures (coverage, volume slice, timeline) and the commands
    page = report.html_path.read_text()
    section = page.split('<section id="trust">')[1].split("</section>")[0]
    assert "Trust: error bounds, drift, distortion" in page and "Not available" not in section
    assert section.count("<img") == 3
    assert f"{100 * pooled['coverage']:.1f} %" in section
    assert "arreg lut check" in section and "arreg run --sim unc-lab-cart-arrives" in section
    flagged = sum("distortion" in f for f in read_frames(run_copy.distortion_frames_csv)["lut"].flags)
    assert f"{flagged} flagged frames shaded" in section
    for name in ("trust_coverage.png", "trust_distortion.png"):
        assert (run_copy.figures / name).stat().st_size > 1000
    inputs = {f["path"] for f in m["provenance"]["inputs"]}
    assert {"trust/coverage.json", "trust/drift.json", "trust/distortion/registration_frames.csv"} <= inputs


def test_trust_section_without_its_files_says_so(run_copy):
    report = build_report(run_copy.root)
    assert "trust" not in report.metrics
    assert report.metrics["missing"]["trust_coverage"] == "no trust/coverage.json"
    assert set(TRUST_PARTS) <= set(report.metrics["missing"])
    assert not set(report.metrics["targets"]) & {"bound_coverage_position_percent", "drift_check_flags_cart_lab"}
    section = report.html_path.read_text().split('<section id="trust">')[1].split("</section>")[0]
    assert section.count("Not available") == 4


@pytest.mark.slow
def test_a_flag_run_without_the_per_frame_columns_still_reports(run_copy, add_trust):
    """A flag run written before the per-frame distortion columns: the counts, no timeline."""
    add_trust(run_copy)
    path = run_copy.distortion_frames_csv
    lines = path.read_text().splitlines()
    keep = [lines[0].split(",").index(c) for c in REQUIRED + ("flags",)]
    path.write_text("\n".join(",".join(line.split(",")[k] for k in keep) for line in lines) + "\n")
    assert "distortion_true_error_mm" not in read_frames(path)["lut"].columns  # older files still read
    report = build_report(run_copy.root)
    section = report.html_path.read_text().split('<section id="trust">')[1].split("</section>")[0]
    assert "no per-frame distortion columns" in section and section.count("<img") == 2
    assert "trust_distortion" not in report.metrics["missing"]


def test_drift_check_on_too_few_readings_is_reported_not_raised(calibration_run, tmp_path):
    """A (--quick) table too small for the drift check: the demo records why and goes on."""
    import shutil

    from arreg.app.demo.trust import write_drift
    from arreg.app.report.layout import RunLayout

    layout = RunLayout.at(tmp_path / "run")
    shutil.copytree(calibration_run.root, layout.root)
    assert load_model(layout.model("lut")).bound is not None
    result = write_drift(layout, 4, seed=2)
    for c in result["checks"].values():
        assert c["verdict"] is None and f"at least {MIN_READINGS}" in c["error"]
