"""The head-to-camera workflow on the simulated rig, with a correction model on the tracker poses."""
import numpy as np
import pytest

from arreg.app.calibration.head_camera import FORMAT, calibrate_head_camera, simulated_stations
from arreg.tracking.landmarks.layout import load_fixture

pytestmark = pytest.mark.gl


class ShiftModel:
    """Stand-in for a correction table: moves every position by 1 mm in x."""

    calls = 0

    def correct(self, position_m, quat_wxyz):
        ShiftModel.calls += 1
        return np.asarray(position_m) + [0.001, 0, 0], np.asarray(quat_wxyz)


def test_simulated_stations_with_a_correction_model(tmp_path, monkeypatch):
    import arreg.calib.correction
    monkeypatch.setattr(arreg.calib.correction, "load_model", lambda path: ShiftModel())
    table = tmp_path / "table.npz"
    table.write_bytes(b"stand-in")
    stations = simulated_stations(load_fixture(), n_stations=6, correction=table)
    assert ShiftModel.calls == 1 and set(stations.sets) == {"raw", "corrected"}
    solved = []
    result = calibrate_head_camera(stations, "pose", inputs={"correction": table},
                                   on_solve=lambda name, solve: solved.append(name))
    assert solved == ["raw", "corrected"]
    r = result.to_json()
    assert r["format"] == FORMAT == "arreg-head-camera/1" and r["stations"] >= 5
    assert set(r["closed_forms"]) == {"tsai", "park", "horaud", "andreff", "daniilidis", "shah", "li"}
    assert np.asarray(r["cam2receiver"]["matrix"]).shape == (4, 4)
    assert r["truth"]["rotation_error_deg"] < 5 and r["truth"]["translation_error_mm"] < 60
    assert "uncorrected" in r and set(r["improvement_from_correction"]) == {"rotation_error_deg", "translation_error_mm"}
    assert r["provenance"]["inputs"]["correction"]["sha256"]
    assert r["provenance"]["lab"] == "unc-lab" and r["provenance"]["rig"].endswith("head_rig.toml")
    assert len(r["residuals"]["leave_one_out_rms_px"]["per_station"]) == r["stations"]
    assert r["tracker_error"]["position_mm_mean"] > 0


def test_the_pipeline_reads_the_result_file(tmp_path):
    """cam2receiver and board2transmitter in the one pose shape: what the pipeline's config reads."""
    from arreg.calib.pose_json import pose_from_json
    import json

    result = calibrate_head_camera(simulated_stations(load_fixture(), n_stations=4, seed=1), "none",
                                   with_leave_one_out=False)
    result.save(tmp_path / "head_camera.json")
    doc = json.loads((tmp_path / "head_camera.json").read_text())
    assert "leave_one_out_rms_px" not in doc["residuals"] and "uncorrected" not in doc
    pose = pose_from_json(doc, "cam2receiver", "cam", "receiver", tmp_path / "head_camera.json")
    np.testing.assert_allclose(pose.as_matrix(), result.main.cam2receiver, atol=1e-9)
    assert doc["fixture"] == load_fixture().record()  # the board a run on this result uses
