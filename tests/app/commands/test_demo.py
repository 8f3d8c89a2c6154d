"""``arreg demo``: the JSON on stdout, and a second run resuming the journal."""
from __future__ import annotations

import json

import pytest

from arreg.app.cli import main
from arreg.app.report.layout import RunLayout


@pytest.mark.slow
def test_demo_json_output_is_json_alone_and_resumes_the_journal(tmp_path, capsys):
    out = tmp_path / "demo"
    argv = ["demo", "--quick", "--out", str(out), "--samples", "300", "--frames", "3", "--no-progress", "--json"]
    assert main(argv) == 0
    first = json.loads(capsys.readouterr().out)  # stdout carries the JSON only
    assert main(argv) == 0
    second = json.loads(capsys.readouterr().out)
    assert second["times_s"]["collect"] < first["times_s"]["collect"]  # nothing left to collect
    metrics = json.loads(RunLayout.at(out).metrics_json.read_text())
    assert metrics["collection"]["samples"] == 300
    # the trust step ran (a --quick flag run of 30 frames in the second process) and the report shows it
    assert {"coverage", "drift", "volume", "distortion_flag"} <= set(metrics["trust"])
    assert metrics["trust"]["distortion_flag"]["n_frames"] == 30 and "trust" in second["times_s"]
    assert "distortion run (beside the steps after correction)" in second["times_s"]
