"""``arreg run``: options to a configuration, one-line errors, the live and replay paths end to end."""
import json
from pathlib import Path

import numpy as np
import pytest

import arreg.app.pipeline.sources.live as live
from arreg.app.cli import build_parser, main
from arreg.app.commands.run import build_config
from arreg.app.pipeline.rig import Rig
from arreg.app.pipeline.sources.simulated import DEFAULT_SENSOR
from arreg.app.render.sim_camera import SimulatedCamera
from arreg.calib.transforms import invert_transform
from arreg.tracking.camera.model import CameraModel
from arreg.tracking.landmarks.layout import load_fixture
from tests.app.camera_fakes import FakeCapture
from tests.app.conftest import N_FRAMES
from tests.app.pipeline.test_run import _rows


def test_cli_errors_are_one_line(tmp_path, capsys):
    assert main(["run", "--video", "x.mkv"]) == 2
    assert "needs --tracker-log" in capsys.readouterr().err
    video, log = tmp_path / "x.mkv", tmp_path / "y.csv"
    # the recording is checked before the calibration folder: a missing video is named first
    assert main(["run", "--video", str(video), "--tracker-log", str(log), "--calib", str(tmp_path / "nope"),
                 "--out", str(tmp_path / "out")]) == 2
    assert capsys.readouterr().err == f"arreg: error: {video}: no such file\n"
    video.touch()
    log.touch()
    assert main(["run", "--video", str(video), "--tracker-log", str(log), "--calib", str(tmp_path),
                 "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("arreg: error:") and "head_camera.json" in err and err.count("\n") == 1
    assert not (tmp_path / "out").exists()  # a failed run leaves no output folder behind
    with pytest.raises(SystemExit) as e:
        main(["run", "--help"])
    assert e.value.code == 0


def test_cli_overlap_flag_default_off_for_latency():
    parser = build_parser()
    assert build_config(parser.parse_args(["run", "--sim"])).overlap is False
    assert build_config(parser.parse_args(["run", "--sim", "--overlap"])).overlap is True
    assert build_config(parser.parse_args(["run", "--sim", "--no-overlap"])).overlap is False


def test_replaying_the_saved_source_measures_the_same(sim_run, tmp_path, capsys):
    _, out, result = sim_run
    src = out / "source"
    code = main(["run", "--video", str(src / "video.mkv"), "--tracker-log", str(src / "tracker_log.csv"),
                 "--calib", str(src / "calib"), "--variants", "raw,lut,lut+vision,vision", "--no-record",
                 "--quiet", "--json", "--out", str(tmp_path)])
    assert code == 0
    replay = json.loads(capsys.readouterr().out)
    a = {(r["frame"], r["variant"]): r for r in _rows(out / "registration_frames.csv")}
    b = {(r["frame"], r["variant"]): r for r in _rows(tmp_path / "registration_frames.csv")}
    assert len(b) == 4 * N_FRAMES
    for key, r in b.items():
        assert r["status"] == a[key]["status"], key
        if r["status"] == "ok":
            # the log stores micrometres and 1e-7 quaternion steps: agreement to a few hundredths of a pixel
            assert abs(float(r["px_median"]) - float(a[key]["px_median"])) < 0.02, key
        assert r["pos_err_mm"] == "nan"  # no truth in a recording
    assert replay["variants"]["lut+vision"]["frames"] == result["variants"]["lut+vision"]["frames"]


def test_cli_live_run_through_a_stand_in_camera(ctx, tmp_path, monkeypatch, capsys, sim_run):
    calib = sim_run[1] / "source" / "calib"
    rig = Rig.default()
    sim = SimulatedCamera(CameraModel.from_fov(640, 480, 60), load_fixture(), DEFAULT_SENSOR, rig.room2world,
                          rig.board2room, ctx=ctx)
    _, cam2world = rig.camera_trajectory(1.0, rate_hz=10)
    try:
        frames = [sim.capture(invert_transform(c), np.random.default_rng(k))[..., ::-1].copy()
                  for k, c in enumerate(cam2world[:3])]
    finally:
        sim.renderer.release()
    fake = FakeCapture(frames)
    monkeypatch.setattr(live.cv2, "VideoCapture", fake)
    code = main(["run", "--camera", "2", "--port", "sim://unc-lab?trajectory=still", "--calib", str(calib),
                 "--latency", "0", "--variants", "raw,lut+vision", "--no-record", "--quiet", "--json",
                 "--out", str(tmp_path)])
    result = json.loads(capsys.readouterr().out)
    assert code == 0 and fake.index == 2 and fake.released
    assert result["n_frames"] == 3 and result["faults"]["frames_in"] == 3 and result["faults"]["video"] is None
    assert (tmp_path / "source" / "video.mkv").is_file()


def test_cli_camera_index_that_does_not_exist_is_one_line(tmp_path, capfd, sim_run):
    calib = sim_run[1] / "source" / "calib"
    index = next(i for i in range(40, 64) if not Path(f"/dev/video{i}").exists())
    code = main(["run", "--camera", str(index), "--port", "sim://unc-lab", "--calib", str(calib), "--latency", "0",
                 "--quiet", "--out", str(tmp_path / "out")])
    err = capfd.readouterr().err  # fd level: OpenCV's own C++ warnings would land here too
    assert code == 2 and err == f"arreg: error: camera {index}: cannot open the camera (no such device, or it is busy)\n"
    assert not (tmp_path / "out" / "registration.json").exists()


def _model_free_calib(sim_run, tmp_path) -> Path:
    """The saved source's calibration without its *.npz models."""
    calib = tmp_path / "calib"
    calib.mkdir()
    for name in ("camera.json", "head_camera.json"):
        (calib / name).write_bytes((sim_run[1] / "source" / "calib" / name).read_bytes())
    return calib


def test_cli_recording_with_a_model_free_calib_folder(sim_run, tmp_path, capsys):
    src, calib = sim_run[1] / "source", _model_free_calib(sim_run, tmp_path)
    args = ["run", "--video", str(src / "video.mkv"), "--tracker-log", str(src / "tracker_log.csv"),
            "--calib", str(calib), "--frames", "6", "--no-record", "--quiet", "--json"]
    assert main([*args, "--variants", "raw,vision,raw+vision", "--out", str(tmp_path / "a")]) == 0
    assert list(json.loads(capsys.readouterr().out)["variants"]) == ["raw", "vision", "raw+vision"]
    assert main([*args, "--out", str(tmp_path / "b")]) == 0  # no model, no --variants: the model-free ones
    result = json.loads(capsys.readouterr().out)
    assert list(result["variants"]) == ["raw", "raw+vision", "raw+pnp", "vision"]
    assert result["variants"]["raw+pnp"]["frames"].get("ok", 0) > 0
    assert main([*args, "--variants", "raw,lut+vision", "--out", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"arreg: error: {calib}: variant 'lut+vision': needs correction model 'lut'")
    assert "lut.npz" in err and err.count("\n") == 1 and not (tmp_path / "c" / "registration.json").exists()


def test_cli_fixture_and_holdout_tags_options(capsys):
    from arreg.tracking.resources import ASSETS_DIR

    a4 = str(ASSETS_DIR / "fixtures" / "board-a4.toml")
    parser = build_parser()
    c = build_config(parser.parse_args(["run", "--sim", "--fixture", a4]))
    assert c.fixture.tag_ids == [10, 11, 12, 13, 14] and c.held_out_tags() == (12,)
    c = build_config(parser.parse_args(["run", "--sim", "--fixture", a4, "--holdout-tags", "10,14"]))
    assert c.held_out_tags() == (10, 14)
    assert build_config(parser.parse_args(["run", "--sim", "--holdout-tags", "0"])).held_out_tags() == (0,)
    assert main(["run", "--sim", "--fixture", a4, "--holdout-tags", "4"]) == 2
    err = capsys.readouterr().err
    assert "holdout_tags: tag 4 is not on the board board-a4.toml" in err and err.count("\n") == 1
    assert main(["run", "--sim", "--holdout-tags", "one"]) == 2
    assert "--holdout-tags: expected comma-separated tag ids" in capsys.readouterr().err
