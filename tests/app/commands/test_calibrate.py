"""``arreg calibrate camera|head-camera``: arguments, the printed summary, the JSON on stdout and on disk."""
import json

import numpy as np
import pytest

from arreg.app.cli import main
from .parse_errors import parse_error

pytestmark = pytest.mark.gl


def test_calibrate_camera_simulated(tmp_path, capsys):
    out = tmp_path / "camera.json"
    assert main(["calibrate", "camera", "--simulate", "--frames", "8", "-o", str(out), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    saved = json.loads(out.read_text())
    assert printed["rms_px"] == saved["rms_px"] < 0.2
    assert max(abs(e) for e in saved["truth"]["focal_error_pct"]) < 0.5
    assert set(saved["std"]) >= {"fx", "fy", "cx", "cy", "k1"}
    # the command that made the file, whoever called main (a shell, a test, a notebook)
    assert saved["provenance"]["command"] == f"arreg calibrate camera --simulate --frames 8 -o {out} --json"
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
    assert "uncorrected" in r and r["provenance"]["inputs"]["correction"]["sha256"]
    err = capsys.readouterr().err
    assert "RESULT vs simulator truth" in err and "LUT-corrected vs raw tracker poses" in err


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


def test_unknown_distortion_model_is_refused_with_the_library_s_names(tmp_path, capsys):
    from arreg.app.commands.calibrate import DIST_MODEL_NAMES
    from arreg.calib.intrinsics import DIST_MODELS

    assert DIST_MODEL_NAMES == tuple(DIST_MODELS)
    with pytest.raises(SystemExit) as exc:
        main(["calibrate", "camera", "--simulate", "--dist-model", "k9", "-o", str(tmp_path / "o.json")])
    assert exc.value.code == 2
    assert "argument --dist-model: invalid choice: 'k9' (choose from " in capsys.readouterr().err
    assert not (tmp_path / "o.json").exists()


def test_head_camera_simulated_on_the_a4_board(tmp_path, capsys):
    from arreg.tracking.landmarks.layout import load_fixture
    from arreg.tracking.resources import ASSETS_DIR

    a4 = ASSETS_DIR / "fixtures" / "board-a4.toml"
    out = tmp_path / "hc.json"
    assert main(["calibrate", "head-camera", "--simulate", "--fixture", str(a4), "--stations", "6",
                 "--refinement", "pose", "--no-loo", "-o", str(out)]) == 0
    r = json.loads(out.read_text())
    assert r["stations"] >= 5 and r["truth"]["rotation_error_deg"] < 5 and r["truth"]["translation_error_mm"] < 60
    assert r["fixture"] == load_fixture(a4).record() and r["provenance"]["inputs"]["fixture"]["sha256"]
    assert "RESULT vs simulator truth" in capsys.readouterr().err


@pytest.mark.parametrize("argv, message", [
    (["calibrate", "camera", "--simulate", "--frames", "0", "-o", "c.json"], "argument --frames: must be >= 1, got 0"),
    (["calibrate", "camera", "--simulate", "--frames", "100000", "-o", "c.json"], "argument --frames: must be <= 500"),
    (["calibrate", "camera", "--images", "none", "--every", "0", "-o", "c.json"], "argument --every: must be >= 1"),
    (["calibrate", "camera", "--simulate", "--passes", "0", "-o", "c.json"], "argument --passes: must be >= 1"),
    (["calibrate", "head-camera", "--simulate", "--stations", "2", "-o", "h.json"], "argument --stations: must be >= 3"),
    (["calibrate", "head-camera", "--simulate", "--pixel-sigma", "0", "-o", "h.json"], "argument --pixel-sigma: must be > 0"),
    (["calibrate", "head-camera", "--simulate", "--latency-s", "nan", "-o", "h.json"], "argument --latency-s: must be a finite"),
])
def test_numeric_options_are_bounded_at_parse_time(argv, message, capsys):
    """Issue 16 part 2: a count or number out of range is refused by argparse, naming the option,
    before any input is read (the inputs named here do not exist)."""
    assert message in parse_error(argv, capsys)
