"""The demo end to end with small numbers: every step's files, the report, the summary."""
from __future__ import annotations

import io
import json

import pytest

from arreg.app.demo import DemoConfig, run_demo
from arreg.app.demo.summary import print_summary
from arreg.app.report.layout import OUTDOORS, TEST_SETS, RunLayout


@pytest.mark.slow
def test_quick_demo_writes_every_step_and_the_report(tmp_path):
    out = tmp_path / "demo"
    result = run_demo(DemoConfig.quick_config(out=str(out), samples=500, frames=6), show_progress=False,
                      log=lambda msg: None)
    text = io.StringIO()
    print_summary(result, text)
    text = text.getvalue()
    layout = RunLayout.at(out)
    for path in (layout.journal, layout.samples_csv, layout.loop_json, layout.aux_json, layout.model("lut"),
                 layout.model("polynomial"), *(layout.test_set(n) for n in (*TEST_SETS, OUTDOORS)),
                 layout.orientation_study_json, layout.registration_json, layout.registration_frames_csv,
                 layout.report_html, layout.metrics_json, layout.demo_json):
        assert path.is_file(), path
    metrics = json.loads(layout.metrics_json.read_text())
    assert {"raw", "lut", "lut+vision"} <= set(metrics["registration"])
    assert metrics["collection"]["samples"] == 500
    assert len(metrics["orientation"]["positions"]) == 9  # the volume's centre and a 2x2x2 grid
    assert metrics["loop"]["errors_vs_truth"]["receiver2tip"]["position_mm"] < 20
    demo = json.loads(layout.demo_json.read_text())
    assert {"collect", "loop", "correction", "orientation", "pipeline", "throughput", "report",
            "total"} <= set(demo["times_s"])
    # the throughput target is judged on lut+vision alone, not on every variant plus the recordings
    alone = metrics["pipeline"]["throughput"]["lut+vision"]
    assert alone["realtime_ratio"] > 0 and metrics["targets"]["pipeline_realtime_ratio"]["value"] == alone["realtime_ratio"]
    assert demo["config"]["samples"] == 500 and demo["seeds"]["collect"] == 1
    # 500 samples may not cover the head: lut variants then report outside_table frames, not a crash.
    assert f"report: {layout.report_html}" in text and "misregistration lut+vision" in text and "targets:" in text
    assert "loop receiver2tip error vs truth" in text
    # each calibration file names the command line that makes it again
    intrinsics = json.loads(layout.intrinsics_json.read_text())
    head_camera = json.loads(layout.head_camera_json.read_text())
    assert intrinsics["provenance"]["command"].startswith("arreg calibrate camera --simulate --frames 8 ")
    assert head_camera["provenance"]["command"].endswith("--no-loo")
    assert set(head_camera["provenance"]["inputs"]) == {"camera", "correction"}
    assert result.to_json()["targets"] == metrics["targets"]
