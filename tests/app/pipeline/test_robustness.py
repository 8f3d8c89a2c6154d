"""Frames the pipeline must survive: looking away (landmarks at the edge, then none), motion
blur, and 1280x720. Marked, never a crash, never a silent wrong number."""
import csv

import numpy as np
import pytest

from arreg.app.pipeline.config import PipelineConfig
from arreg.app.pipeline.rig import Rig
from arreg.app.pipeline.run import run_pipeline
from arreg.calib import rotations as rot

YAW_START_S, YAW_END_S = 3.68, 3.95  # the simulated host clock: frames start ~3.56 s (after FOB start-up)


def _look_away_trajectory(path):
    """Receiver looking at the board, then turning 75 deg away about the vertical."""
    traj = Rig.default().receiver_trajectory(1.0, rate_hz=10)
    p, q = traj.position_m[0], traj.quat_wxyz[0]
    t = np.linspace(0.0, 10.0, 401)
    yaw = np.radians(75) * np.clip((t - YAW_START_S) / (YAW_END_S - YAW_START_S), 0, 1)
    qs = rot.quat_multiply(rot.quat_from_rotvec(np.outer(yaw, [0, 0, 1])), np.tile(q, (len(t), 1)))
    with open(path, "w") as f:
        f.write("t,x,y,z,qw,qx,qy,qz\n")
        for ti, qi in zip(t, rot.canonical(qs)):
            f.write(f"{ti},{p[0]},{p[1]},{p[2]},{qi[0]},{qi[1]},{qi[2]},{qi[3]}\n")


@pytest.fixture(scope="module")
def model_path(sim_run):
    return str(sim_run[1] / "source" / "calib" / "lut.npz")


def _rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


@pytest.mark.slow
def test_looking_away_with_motion_blur_is_marked_not_crashed(tmp_path, model_path, ctx):
    _look_away_trajectory(tmp_path / "away.csv")
    config = PipelineConfig.simulated("unc-lab", models={"lut": model_path}, n_frames=16,
                                      variants=["raw", "lut+vision", "lut+pnp", "vision"],
                                      trajectory=str(tmp_path / "away.csv"), motion_blur_samples=2,
                                      exposure_s=1 / 60, record=False)
    result = run_pipeline(config, tmp_path / "out", show_progress=False, ctx=ctx)
    rows = _rows(tmp_path / "out" / "registration_frames.csv")
    by = {(int(r["frame"]), r["variant"]): r for r in rows}
    first, last = by[(0, "lut+vision")], by[(15, "lut+vision")]
    assert first["status"] == "ok" and int(first["n_landmarks_used"]) >= 8
    assert float(first["px_median"]) < 2.0  # motion blur at the start is small
    assert last["status"] == "no_landmarks" and last["n_landmarks_used"] == "0" and last["px_median"] == "nan"
    assert by[(15, "vision")]["status"] == "no_landmarks" and by[(15, "lut+pnp")]["status"] == "no_landmarks"
    assert by[(15, "raw")]["status"] == "ok" and by[(15, "raw")]["n_features_measured"] == "0"
    for r in rows:  # whatever was measured is finite and came with features
        if r["px_median"] != "nan":
            assert int(r["n_features_measured"]) > 0 and np.isfinite(float(r["px_max"]))
    frames = result["variants"]["lut+vision"]["frames"]
    assert frames["ok"] >= 3 and frames["no_landmarks"] >= 3


@pytest.mark.slow
def test_1280x720(tmp_path, model_path, ctx):
    config = PipelineConfig.simulated("unc-lab", models={"lut": model_path}, n_frames=6, size=(1280, 720),
                                      variants=["raw", "lut", "lut+vision", "truth"], record=True, stills=[2])
    result = run_pipeline(config, tmp_path, show_progress=False, ctx=ctx)
    v = result["variants"]
    assert v["lut+vision"]["frames"] == {"ok": 6}
    assert v["lut+vision"]["pixels"]["median"] <= 2.0 < v["raw"]["pixels"]["median"]
    assert v["truth"]["pixels"]["median"] < 0.3
    assert (tmp_path / "stills" / "frame00002_lut_vision.png").is_file()


@pytest.mark.slow
def test_tracker_latency_is_estimated_from_the_frames(tmp_path, model_path, ctx):
    config = PipelineConfig.simulated("unc-lab", models={"lut": model_path}, n_frames=45, variants=["lut+vision"],
                                      sim_latency_s=0.05, tracker_latency_s=None, record=False)
    result = run_pipeline(config, tmp_path, show_progress=False, ctx=ctx)
    lat = result["tracker_latency"]
    assert lat["true_s"] == 0.05 and lat["estimate"]["correlation"] > 0.8
    assert abs(lat["used_s"] - 0.05) < 0.008


def test_estimated_calibration_is_used_by_the_pipeline_not_by_the_simulator(ctx):
    from arreg.app.pipeline.sources.simulated import SimSource
    from arreg.calib.transforms import transform_from
    from arreg.tracking.camera.model import CameraModel

    rig = Rig.default()
    est_cam = CameraModel.from_fov(640, 480, 60.3)
    est_x = transform_from(rot.matrix_from_quat(rot.quat_from_rotvec([0.0, 0.01, 0.0])) @ rig.cam2receiver[:3, :3],
                           rig.cam2receiver[:3, 3])
    source = SimSource(PipelineConfig.simulated("unc-lab", camera=est_cam, cam2receiver=est_x, n_frames=2), ctx)
    try:
        assert source.camera is est_cam and source.sim_camera.camera is source.true_camera
        np.testing.assert_allclose(source.true_camera.K, CameraModel.from_fov(640, 480, 60).K)
        np.testing.assert_allclose(source.cam2receiver, est_x)
        np.testing.assert_allclose(source.true_cam2receiver, rig.cam2receiver)
        frame, truth = next(source.frames())
        p, q = source.trajectory.at(frame.t_s)
        from arreg.calib.transforms import transform_from_pq
        np.testing.assert_allclose(truth, transform_from_pq(p, q) @ rig.cam2receiver)
    finally:
        source.close()


@pytest.mark.slow
def test_head_camera_tools_rig_with_lens_distortion(tmp_path, ctx):
    config = PipelineConfig.simulated("unc-lab", models={}, rig="head", n_frames=4,
                                      variants=["raw", "raw+vision", "truth"], record=False)
    result = run_pipeline(config, tmp_path, show_progress=False, ctx=ctx)
    v = result["variants"]
    assert result["config"]["rig"] == "head"
    assert v["truth"]["pixels"]["median"] < 0.3  # distorted render, detection and projection agree
    assert v["raw+vision"]["pixels"]["median"] < v["raw"]["pixels"]["median"] / 3
