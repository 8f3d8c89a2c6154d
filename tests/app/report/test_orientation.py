"""The report's orientation-dependence section: study.json in, metrics and HTML out."""
from __future__ import annotations

import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.calib.correction import build_model, save_model
from arreg.calib.errors import InputError
from arreg.calib.readings_csv import read_readings
from arreg.calib.samples import summarize_samples
from arreg.app.studies import orientation_dependence as st
from arreg.app.demo import DemoConfig
from arreg.app.demo.steps import step_orientation
from arreg.app.report.build import build_report
from arreg.app.report.layout import RunLayout
from arreg.app.report.orientation import (_load_splits, aware_method_rows, load_study, mapped_positions, split_parts,
                                          splits_json_path)

@pytest.mark.slow
def test_section_metrics_and_figures(run_copy, studies, add_study):
    add_study(run_copy)
    report = build_report(run_copy.root)
    m = json.loads(report.metrics_path.read_text())
    assert "orientation" not in m["missing"]
    rows = m["orientation"]["positions"]
    sweeps = studies[1]
    assert len(rows) == len(sweeps) == 3
    for row, s in zip(rows, sweeps):
        assert_allclose(row["position_m"], s.position_m)
        assert row["orientations"] == len(s.angles_deg) == 90
        assert_allclose(row["orientation_deg_rms_left_by_position_model"], s.stats["orientation_left_by_3d_deg"])
        assert_allclose(row["explained_fraction_orientation"], s.stats["orientation_explained_by_orientation"])
        assert_allclose(row["explained_fraction_position"], s.stats["position_explained_by_orientation"])
        # the RMS about the mean, recomputed from the sweep's own errors, bounds the left-over error's size
        assert 0 < row["orientation_deg_rms_left_by_position_model"] <= np.sqrt((s.orientation_error_deg ** 2).mean())
        assert 0.5 < row["explained_fraction_orientation"] <= 1.0  # the simulated receiver's coils are imperfect
    assert m["orientation"]["lab"] == "unc-lab" and m["orientation"]["seed"] == 4
    assert "orientation/study.json" in {f["path"] for f in m["provenance"]["inputs"]}
    page = report.html_path.read_text()
    section = page.split('<section id="orientation">', 1)[1].split("</section>", 1)[0]
    assert "<h2>Orientation dependence</h2>" in section
    mapped = mapped_positions(sweeps)
    assert 2 <= len(mapped) <= 3 and 0 in mapped
    assert section.count("data:image/png;base64,") == len(mapped) + 1  # the maps and error vs angles
    assert section.count("<tr>") == 1 + 3  # header and one row per position
    # this run has lut and polynomial only: the section says the orientation-aware rows are absent
    assert "Not available: no orientation-aware model" in section and "lut, polynomial" in section


@pytest.mark.slow
def test_orientation_aware_models_are_compared_with_lut(run_copy, add_study):
    add_study(run_copy)
    samples = summarize_samples(read_readings(run_copy.samples_csv))
    save_model(build_model("orientation-lut", samples, bound=False), run_copy.model("orientation-lut"))
    m = build_report(run_copy.root).metrics
    assert set(m["methods"]) == {"lut", "polynomial", "orientation-lut"}
    rows, why_not = aware_method_rows(m)
    assert why_not is None and [r[0] for r in rows] == ["lut", "orientation-lut"]
    lut, aware = m["methods"]["lut"], m["methods"]["orientation-lut"]
    assert_allclose(rows[1][2], aware["orientation_deg"]["after"]["mean"] / lut["orientation_deg"]["after"]["mean"])
    assert_allclose(rows[1][3], aware["orientation_deg"]["after"]["mean"] / aware["orientation_deg"]["before"]["mean"])
    assert_allclose(rows[1][5], aware["position_mm"]["after"]["mean"] / lut["position_mm"]["after"]["mean"])
    page = run_copy.report_html.read_text()
    assert "<td>orientation-lut</td>" in page.split('<section id="methods">', 1)[1].split("</section>", 1)[0]


def test_missing_study_is_said(run_copy):
    report = build_report(run_copy.root)
    assert report.metrics["missing"]["orientation"] == "no orientation/study.json"
    assert "orientation" not in report.metrics
    assert "Not available: no orientation/study.json" in report.html_path.read_text()


@pytest.mark.parametrize("edit, match", [
    (lambda d: d.update(schema="other/1"), "schema: expected 'arreg.orientation-study/1'"),
    # the fixture's sweeps have 90 orientations
    (lambda d: d["positions"][1]["orientation_error_deg"].pop(), r"positions\[1\].orientation_error_deg: expected 90"),
    (lambda d: d["positions"][0]["stats"].pop("orientation_left_by_3d_deg"),
     r"positions\[0\].stats: missing orientation_left_by_3d_deg"),
    (lambda d: d.update(angles_deg=[[0, 0]]), "angles_deg: expected 1 x 3"),
    (lambda d: d.update(positions=[]), "positions: missing or empty"),
])
def test_malformed_study_is_an_input_error_and_writes_nothing(run_copy, add_study, edit, match):
    add_study(run_copy)
    data = json.loads(run_copy.orientation_study_json.read_text())
    edit(data)
    run_copy.orientation_study_json.write_text(json.dumps(data))
    with pytest.raises(InputError, match=match):
        build_report(run_copy.root)
    assert not run_copy.report_html.exists() and not run_copy.metrics_json.exists()


def test_demo_step_is_deterministic_and_round_trips(tmp_path):
    cfg = DemoConfig.quick_config(orientation_per_axis=1)
    files = []
    for name in ("a", "b"):
        layout = RunLayout.at(tmp_path / name)
        step_orientation(cfg, layout)
        files.append((layout.orientation_study_json.read_bytes(),
                      splits_json_path(layout.orientation_study_json).read_bytes()))
    assert files[0] == files[1]
    study = load_study(RunLayout.at(tmp_path / "a").orientation_study_json)
    assert study.lab == cfg.lab and len(study.positions) == 1
    assert len(study.positions[0].angles_deg) == len(st.orientation_grid(45.0, 30.0))
    # the split comparison beside it: --quick builds no orientation-aware table, the step scores the best one
    assert list(study.splits) == ["random", "orientation"]
    assert [r["method"] for r in study.splits["orientation"]["methods"]] == ["lut", "orientation-poly"]
    table = "".join(split_parts(study.splits))
    assert table.count("<tr>") == 1 + 2 * 2 and "trained within 70° of level, tested at 110° or more" in table


def test_constant_left_by_3d_is_explained_as_the_receivers_rotated_coil_triad(studies):
    from arreg.app.report.orientation import OrientationStudy, coil_triad_rotation_deg, left_by_3d_note

    lab, sweeps = studies
    study = OrientationStudy(lab.name, lab.receiver_serial, 4, {}, sweeps)
    rows = [{"orientation_deg_rms_left_by_position_model": s.stats["orientation_left_by_3d_deg"]} for s in sweeps]
    # the unc-lab receiver's coil triad is turned 1.77 deg in its housing (assets/labs/unc-lab.toml)
    assert coil_triad_rotation_deg("unc-lab") == pytest.approx(1.77, abs=0.01)
    note = left_by_3d_note(study, rows)
    assert "at every position" in note and "(1.77 deg in unc-lab&#x27;s receiver)" in note
    # left-overs that differ from position to position are only reported, not explained away
    varied = left_by_3d_note(study, [{"orientation_deg_rms_left_by_position_model": v} for v in (0.5, 1.6)])
    assert "ranges 0.50-1.60" in varied and "coil triad" not in varied


def test_malformed_splits_json_is_an_input_error(tmp_path):
    path = tmp_path / "splits.json"
    path.write_text(json.dumps({"splits": {"random": {"methods": [{"method": "lut", "evaluated": "many"}]}}}))
    with pytest.raises(InputError, match="splits.random.methods"):
        _load_splits(path)
    assert _load_splits(tmp_path / "none.json") is None
