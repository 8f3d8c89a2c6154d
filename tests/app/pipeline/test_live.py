"""The live source wired to a FOB on a sim:// port and a stand-in camera (no devices here)."""

import cv2
import numpy as np
import pytest

import arreg.app.pipeline.sources.live as live
from tests.app.camera_fakes import FakeCapture
from arreg.app.pipeline.config import PipelineConfig
from arreg.app.pipeline.rig import Rig
from arreg.app.pipeline.run import run_pipeline
from arreg.app.pipeline.sources.simulated import DEFAULT_SENSOR
from arreg.app.render.sim_camera import SimulatedCamera
from arreg.calib.errors import InputError
from arreg.calib.transforms import invert_transform
from arreg.tracking.camera.model import CameraModel
from arreg.tracking.fob.log import read_log
from arreg.tracking.landmarks.layout import load_fixture


def _config(rig, camera, **kw):
    return PipelineConfig(source="live", camera=camera, cam2receiver=rig.cam2receiver, board2world=rig.board2world,
                          port="sim://unc-lab?trajectory=still", variants=["raw", "lut+vision"], n_frames=10,
                          record=False, **kw)


def _first_view(ctx, rig, camera):
    """The simulated camera's frame (RGB) at the start of the rig's trajectory, and its cam2world."""
    sim = SimulatedCamera(camera, load_fixture(), DEFAULT_SENSOR, rig.room2world, rig.board2room, ctx=ctx)
    _, cam2world = rig.camera_trajectory(1.0, rate_hz=10)
    try:
        return sim.capture(invert_transform(cam2world[0]), np.random.default_rng(0)), cam2world[0]
    finally:
        sim.renderer.release()


def test_live_run_reads_the_tracker_per_frame_and_saves_a_replayable_source(ctx, tmp_path, monkeypatch, sim_run):
    rig, camera = Rig.default(), CameraModel.from_fov(640, 480, 60)
    rgb, _ = _first_view(ctx, rig, camera)
    fake = FakeCapture([rgb[..., ::-1].copy() for _ in range(6)])  # ends before n_frames
    monkeypatch.setattr(live.cv2, "VideoCapture", fake)
    model = str(sim_run[1] / "source" / "calib" / "lut.npz")
    result = run_pipeline(_config(rig, camera, models={"lut": model}, camera_index=0), tmp_path, show_progress=False, ctx=ctx)
    assert result["n_frames"] == 6 and fake.released and fake.index == 0
    assert fake.props == {cv2.CAP_PROP_FRAME_WIDTH: 640.0, cv2.CAP_PROP_FRAME_HEIGHT: 480.0}
    # A "still" receiver is not where the camera was: the numbers are wrong but present and marked ok;
    # the hybrid fixes the orientation from the landmarks it sees.
    v = result["variants"]
    assert v["raw"]["frames"] == {"ok": 6} and v["lut+vision"]["frames"] == {"ok": 6}
    assert v["lut+vision"]["pixels"]["count"] > 0
    src = tmp_path / "source"
    for name in ("video.mkv", "tracker_log.csv", "frame_times.csv", "calib/camera.json", "calib/head_camera.json"):
        assert (src / name).is_file(), name
    times = np.loadtxt(src / "frame_times.csv", delimiter=",", skiprows=1)[:, 1]
    log_t = read_log(src / "tracker_log.csv").readings.t_host_s
    assert len(times) == 6 and np.all(np.diff(times) > 0) and log_t[-1] >= times[-1]


def test_live_needs_a_fixed_latency_and_a_camera(monkeypatch):
    rig, camera = Rig.default(), CameraModel.from_fov(640, 480, 60)
    with pytest.raises(InputError, match="fixed latency"):
        live.LiveSource(_config(rig, camera, tracker_latency_s=None, camera_index=0))

    closed = FakeCapture([], opened=False)
    monkeypatch.setattr(live.cv2, "VideoCapture", closed)
    with pytest.raises(InputError, match="cannot open the camera"):
        live.LiveSource(_config(rig, camera, camera_index=3))
    assert closed.index == 3 and closed.released


@pytest.mark.timeout(60)
def test_live_run_reads_an_openigtlink_tracker(ctx, tmp_path, monkeypatch):
    """``arreg run --camera N --port igtl://...``: the receiver's true pose streamed in mm at 100 Hz by a
    loopback OpenIGTLink sender; the raw variant then registers as well as the truth allows."""
    from tests.igtl_servers import streaming

    rig, camera = Rig.default(), CameraModel.from_fov(640, 480, 60)
    rgb, cam2world = _first_view(ctx, rig, camera)
    receiver2transmitter = cam2world @ invert_transform(rig.cam2receiver)
    wire = receiver2transmitter.copy()
    wire[:3, 3] *= 1000.0  # OpenIGTLink carries millimetres
    monkeypatch.setattr(live.cv2, "VideoCapture", FakeCapture([rgb[..., ::-1].copy() for _ in range(5)]))
    with streaming("EMSensorToTracker", wire) as sender:
        config = _config(rig, camera, camera_index=0).with_(port=f"{sender.url_base}/EMSensorToTracker",
                                                            variants=["raw", "vision"])
        result = run_pipeline(config, tmp_path, show_progress=False, ctx=ctx)
    raw = result["variants"]["raw"]
    assert result["n_frames"] == 5 and raw["frames"] == {"ok": 5}
    assert raw["pixels"]["median"] < 1.0  # the true pose, through float32 millimetres
    log = read_log(tmp_path / "source" / "tracker_log.csv")
    assert log.meta["protocol"] == "openigtlink" and np.isfinite(log.readings.t_sender_s).all()
