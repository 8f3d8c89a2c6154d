"""``arreg calibrate camera|head-camera`` end to end on the simulated lab (small)."""
import json

import numpy as np
import pytest

from arreg.app.cli import main

pytestmark = pytest.mark.gl


def test_calibrate_camera_simulated(tmp_path, capsys):
    out = tmp_path / "camera.json"
    assert main(["calibrate", "camera", "--simulate", "--frames", "8", "-o", str(out), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    saved = json.loads(out.read_text())
    assert printed["rms_px"] == saved["rms_px"] < 0.2
    assert max(abs(e) for e in saved["truth"]["focal_error_pct"]) < 0.5
    assert set(saved["std"]) >= {"fx", "fy", "cx", "cy", "k1"}
    from arreg.tracking.camera.model import load_camera
    assert load_camera(out).size == (640, 480)


class ShiftModel:
    """Stand-in for a correction table: moves every position by 1 mm in x."""

    calls = 0

    def correct(self, position_m, quat_wxyz):
        ShiftModel.calls += 1
        return np.asarray(position_m) + [0.001, 0, 0], np.asarray(quat_wxyz)


def test_head_camera_simulated_with_correction_hook(tmp_path, capsys, monkeypatch):
    import arreg.calib.correction
    monkeypatch.setattr(arreg.calib.correction, "load_model", lambda path: ShiftModel())
    table = tmp_path / "table.npz"
    table.write_bytes(b"stand-in")
    out = tmp_path / "hc.json"
    rc = main(["calibrate", "head-camera", "--simulate", "--stations", "6", "--refinement", "pose",
               "--correction", str(table), "-o", str(out)])
    assert rc == 0 and ShiftModel.calls == 1
    r = json.loads(out.read_text())
    assert r["format"] == "arreg-head-camera/1" and r["stations"] >= 5
    assert set(r["closed_forms"]) == {"tsai", "park", "horaud", "andreff", "daniilidis", "shah", "li"}
    assert np.asarray(r["cam2receiver"]["matrix"]).shape == (4, 4)
    assert r["truth"]["rotation_error_deg"] < 5 and r["truth"]["translation_error_mm"] < 60
    assert "uncorrected" in r and set(r["improvement_from_correction"]) == {"rotation_error_deg", "translation_error_mm"}
    assert r["provenance"]["inputs"]["correction"]["sha256"]
    assert len(r["residuals"]["leave_one_out_rms_px"]["per_station"]) == r["stations"]
    err = capsys.readouterr().err
    assert "RESULT vs simulator truth" in err


def test_head_camera_recording_needs_inputs(tmp_path, capsys):
    assert main(["calibrate", "head-camera", "--video", str(tmp_path / "v.avi"), "-o", str(tmp_path / "o.json")]) == 2
    assert "--tracker-log: required" in capsys.readouterr().err
    assert not (tmp_path / "o.json").exists()


def test_bad_camera_file_is_a_one_line_error(tmp_path, capsys):
    bad = tmp_path / "cam.json"
    bad.write_text("{")
    rc = main(["calibrate", "head-camera", "--simulate", "--stations", "3", "--camera", str(bad),
               "-o", str(tmp_path / "o.json")])
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err.startswith("arreg: error: ") and "not valid JSON" in err


def test_calibrate_camera_from_a_video_and_an_image_folder(tmp_path):
    import cv2

    from arreg.app.render.head_rig import HeadRig
    from arreg.app.render.sim_camera import SimulatedCamera
    from arreg.tracking.camera.model import load_camera
    from arreg.tracking.landmarks.layout import load_fixture

    rig = HeadRig.from_toml()
    sim = SimulatedCamera(rig.camera, load_fixture(), rig.sensor)
    rng = np.random.default_rng(3)
    frames = [sim.capture(v, rng) for v in sim.board_views(8, rng, distance_m=(0.4, 0.7), max_tilt_deg=45)]
    video = tmp_path / "board.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"FFV1"), 30, rig.camera.size)
    (tmp_path / "img").mkdir()
    for i, f in enumerate(frames):
        writer.write(f[..., ::-1].copy())
        cv2.imwrite(str(tmp_path / "img" / f"{i:02d}.png"), f[..., ::-1])
    writer.release()
    for source in (["--video", str(video)], ["--images", str(tmp_path / "img")]):
        out = tmp_path / "cam.json"
        assert main(["calibrate", "camera", *source, "-o", str(out)]) == 0
        cam = load_camera(out)
        assert abs(cam.K[0, 0] / rig.camera.K[0, 0] - 1) < 0.005
