"""The demo on another board: its calibration steps and its pipeline see the fixture it names."""
from __future__ import annotations

import json

import numpy as np
import pytest

from arreg.app.demo import DemoConfig
from arreg.app.demo.steps import _pipeline_config, step_intrinsics
from arreg.app.report.layout import RunLayout
from arreg.calib.pose_json import pose_to_json
from arreg.tracking.landmarks.layout import load_fixture
from arreg.tracking.resources import ASSETS_DIR

A4 = str(ASSETS_DIR / "fixtures" / "board-a4.toml")


@pytest.mark.gl
def test_demo_fixture_reaches_the_camera_calibration_and_the_pipeline(tmp_path):
    cfg = DemoConfig.quick_config(out=str(tmp_path / "demo"), fixture=A4)
    layout = RunLayout.at(cfg.out)
    layout.intrinsics_json.parent.mkdir(parents=True, exist_ok=True)
    step_intrinsics(cfg, layout)
    doc = json.loads(layout.intrinsics_json.read_text())
    assert doc["fixture"] == load_fixture(A4).record()
    assert f"--fixture {A4}" in doc["provenance"]["command"] and "fixture" in doc["provenance"]["inputs"]
    layout.head_camera_json.parent.mkdir(parents=True, exist_ok=True)
    layout.head_camera_json.write_text(json.dumps({"cam2receiver": pose_to_json(np.eye(4))}))
    config = _pipeline_config(cfg, layout, ["raw", "vision"], 2)
    assert config.fixture.tag_ids == [10, 11, 12, 13, 14] and config.held_out_tags() == (12,)
    assert _pipeline_config(DemoConfig.quick_config(out=cfg.out), layout, ["raw"], 2).fixture == load_fixture()
