"""Another board end to end: calibrate on the A4 fixture, run the simulation on it, replay the
recording on a model-free calibration folder that remembers the board."""
import csv
import json

import cv2
import pytest

from arreg.app.cli import main
from arreg.tracking.camera.frame_sources import VideoFileSource
from arreg.tracking.landmarks.apriltags import TagDetector
from arreg.tracking.landmarks.layout import DEFAULT_FIXTURE, load_fixture
from arreg.tracking.resources import ASSETS_DIR

A4 = ASSETS_DIR / "fixtures" / "board-a4.toml"
MODEL_FREE = ["raw", "raw+vision", "raw+pnp", "vision"]


@pytest.mark.gl
@pytest.mark.timeout(180)
def test_a4_board_calibrate_simulate_and_replay(tmp_path, capsys):
    fixture = load_fixture(A4)
    calib, sim, replay = tmp_path / "calib", tmp_path / "sim", tmp_path / "replay"
    calib.mkdir()
    assert main(["calibrate", "camera", "--simulate", "--fixture", A4, "--frames", "8",
                 "-o", calib / "camera.json"]) == 0
    assert main(["calibrate", "head-camera", "--simulate", "--fixture", A4, "--camera", calib / "camera.json",
                 "--stations", "8", "--no-loo", "-o", calib / "head_camera.json"]) == 0
    capsys.readouterr()
    # the head-camera tool's rig, fed its results (as the demo does), saving what it showed
    assert main(["run", "--sim", "--rig", "head", "--fixture", A4, "--intrinsics", calib / "camera.json",
                 "--head-camera", calib / "head_camera.json", "--variants", "raw,raw+vision,vision,truth",
                 "--frames", "10", "--save-source", "--no-record", "--quiet", "--out", sim]) == 0
    src = sim / "source"
    capsys.readouterr()
    # no *.npz, no --fixture, no --variants: the model-free variants on the board calib/ recorded
    assert main(["run", "--video", src / "video.mkv", "--tracker-log", src / "tracker_log.csv", "--calib", calib,
                 "--no-record", "--quiet", "--json", "--out", replay]) == 0
    captured = capsys.readouterr()
    result = json.loads(captured.out)
    assert "warning" not in captured.err
    assert list(result["variants"]) == MODEL_FREE
    assert result["fixture"] == fixture.record() and result["fixture"]["file"] == "board-a4.toml"
    assert json.loads((replay / "registration.json").read_text())["fixture"]["sha256"] == fixture.sha256
    for name in MODEL_FREE:  # misregistration measured on every frame
        v = result["variants"][name]
        assert v["frames"] == {"ok": 10} and v["frames_measured"] == 10 and v["pixels"]["count"] > 10 * 20
    assert result["variants"]["raw+vision"]["pixels"]["median"] < result["variants"]["raw"]["pixels"]["median"]
    assert result["variants"]["vision"]["pixels"]["median"] < 1.0
    with open(replay / "registration_frames.csv") as f:
        rows = [r for r in csv.DictReader(f) if r["variant"] == "raw+vision"]
    assert all(int(r["n_landmarks_used"]) == 4 * 4 for r in rows)  # the four correcting tags, 12 held out
    frame = next(iter(VideoFileSource(src / "video.mkv")))
    ids = {d.tag_id for d in TagDetector().detect(cv2.cvtColor(frame.image, cv2.COLOR_RGB2GRAY))}
    assert ids == set(fixture.tag_ids) == {10, 11, 12, 13, 14}

    # the packaged board named instead: one warning naming both, and no tag of it in view
    assert main(["run", "--video", src / "video.mkv", "--tracker-log", src / "tracker_log.csv", "--calib", calib,
                 "--fixture", DEFAULT_FIXTURE, "--variants", "raw,vision", "--frames", "3", "--no-record",
                 "--quiet", "--json", "--out", tmp_path / "wrong"]) == 0
    captured = capsys.readouterr()
    warnings = [line for line in captured.err.splitlines() if "warning" in line]
    assert len(warnings) == 1 and str(DEFAULT_FIXTURE) in warnings[0] and str(A4) in warnings[0]
    assert json.loads(captured.out)["variants"]["vision"]["frames"] == {"no_landmarks": 3}
