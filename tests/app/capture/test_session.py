"""``arreg capture``: a stand-in camera and a tracker (sim:// FOB, loopback OpenIGTLink) recorded together."""
import json
import numpy as np
import pytest

import arreg.tracking.camera.live_capture as live_capture
from arreg.app.capture.session import capture_session
from arreg.app.cli import main
from arreg.app.pipeline.frame_times import read_frame_times
from arreg.calib.errors import InputError
from arreg.tracking.camera.frame_sources import VideoFileSource
from arreg.tracking.fob.log import read_log
from tests.app.camera_fakes import FakeCapture
from tests.igtl_servers import streaming


def _frames(n, size=(64, 48)):
    rng = np.random.default_rng(0)
    return [rng.integers(0, 256, (size[1], size[0], 3), dtype=np.uint8) for _ in range(n)]


def test_capture_writes_a_lossless_video_its_frame_times_and_the_tracker_log(tmp_path, monkeypatch):
    bgr = _frames(6)
    monkeypatch.setattr(live_capture.cv2, "VideoCapture", FakeCapture([f.copy() for f in bgr]))
    out = tmp_path / "cap"
    s = capture_session(0, "sim://unc-lab?trajectory=still", out, 4, size=(64, 48))
    assert s.frames == 4 and s.ended_by == "count" and s.readings > 0
    monkeypatch.undo()  # cv2.VideoCapture is OpenCV's again, to decode the file
    decoded = [f.image for f in VideoFileSource(out / "video.mkv")]
    assert len(decoded) == 4 and all(np.array_equal(d, b[..., ::-1]) for d, b in zip(decoded, bgr))  # FFV1: exact
    times = read_frame_times(out / "frame_times.csv")
    log = read_log(out / "tracker_log.csv")
    assert len(times) == 4 and np.all(np.diff(times) >= 0)
    assert float(log.meta["video_t0_s"]) == times[0] and log.meta["port"] == "sim://unc-lab?trajectory=still"
    assert log.readings.t_host_s[-1] >= times[-1]  # the tracker was read past the last frame


def test_capture_ends_when_the_camera_stops_and_keeps_what_it_saw(tmp_path, monkeypatch):
    monkeypatch.setattr(live_capture.cv2, "VideoCapture", FakeCapture(_frames(3)))
    s = capture_session(0, "sim://unc-lab?trajectory=still", tmp_path / "cap", None, size=(64, 48))
    assert s.frames == 3 and s.ended_by == "camera stopped"


@pytest.mark.timeout(30)
def test_capture_of_an_openigtlink_tracker_keeps_the_senders_stamps(tmp_path, monkeypatch):
    monkeypatch.setattr(live_capture.cv2, "VideoCapture", FakeCapture(_frames(5)))
    pose = np.eye(4)
    pose[:3, 3] = [100.0, 0.0, 500.0]  # mm
    with streaming("EMSensorToTracker", pose, period_s=0.005) as sender:
        s = capture_session(0, f"{sender.url_base}/EMSensorToTracker", tmp_path / "cap", 5, size=(64, 48))
    log = read_log(tmp_path / "cap" / "tracker_log.csv")
    assert s.frames == 5 and log.meta["protocol"] == "openigtlink"
    assert np.allclose(log.readings.position_m, [0.1, 0.0, 0.5]) and np.isfinite(log.readings.t_sender_s).all()


def test_bad_output_or_camera_is_one_line_before_any_work_and_leaves_nothing(tmp_path, monkeypatch, capsys):
    full = tmp_path / "full"
    full.mkdir()
    (full / "x").write_text("precious")
    opened = FakeCapture(_frames(2))
    monkeypatch.setattr(live_capture.cv2, "VideoCapture", opened)
    assert main(["capture", "--camera", "0", "--port", "sim://unc-lab", "-o", str(full)]) == 2
    assert opened.index is None  # refused before the camera was opened
    assert "is not empty" in capsys.readouterr().err and (full / "x").read_text() == "precious"
    monkeypatch.setattr(live_capture.cv2, "VideoCapture", FakeCapture([], opened=False))
    assert main(["capture", "--camera", "3", "--port", "sim://unc-lab", "-o", str(tmp_path / "new")]) == 2
    assert "camera 3: cannot open the camera" in capsys.readouterr().err and not (tmp_path / "new").exists()
    monkeypatch.setattr(live_capture.cv2, "VideoCapture", FakeCapture(_frames(2, size=(32, 24))))
    with pytest.raises(InputError, match="frame 0: is 32x24, asked for 64x48"):
        capture_session(0, "sim://unc-lab?trajectory=still", tmp_path / "wrong", 2, size=(64, 48))
    assert not (tmp_path / "wrong").exists()


def test_cli_prints_one_line_or_json(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(live_capture.cv2, "VideoCapture", FakeCapture(_frames(3)))
    assert main(["capture", "--camera", "0", "--port", "sim://unc-lab?trajectory=still", "-o", str(tmp_path / "c"),
                 "--frames", "2", "--size", "64x48", "--no-progress", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["frames"] == 2 and summary["folder"] == str(tmp_path / "c")
    with pytest.raises(SystemExit) as exit_:  # an argparse type: refused while parsing
        main(["capture", "--camera", "0", "--port", "sim://", "-o", str(tmp_path / "d"), "--size", "64"])
    assert exit_.value.code == 2
    assert "--size: expected WIDTHxHEIGHT" in capsys.readouterr().err and not (tmp_path / "d").exists()
