"""The dynamic-distortion flag: the landmark receiver position and its covariance, the per-frame
test, its score against the truth, and a 600-frame run of the lab where a cart is wheeled in."""
import csv
import json

import numpy as np
import pytest

from arreg.app.pipeline.config import PipelineConfig
from arreg.app.pipeline.distortion_flag import (CHI3_95, NO_BOUND_TRACKER_M, DistortionFlag, landmark_receiver)
from arreg.app.pipeline.distortion_score import TRUE_ERROR_M, crossing_delays, score
from arreg.app.pipeline.hybrid import Landmarks
from arreg.app.pipeline.run import run_pipeline
from arreg.app.pipeline.tracker_stream import OK, FrameReading
from arreg.calib import rotations as rot
from arreg.calib.correction import load_model, save_model
from arreg.calib.transforms import invert_transform, transform_from
from arreg.tracking.camera.model import CameraModel

CAMERA = CameraModel.from_fov(640, 480, 60.0)
# the board 0.5 m in front of the camera; the receiver 5 cm beside the camera (the pipeline rig's lever)
BOARD2WORLD = transform_from(rot.matrix_from_quat(rot.quat_from_rotvec(np.array([0.1, -0.2, 0.05]))),
                             np.array([0.3, 0.1, 0.4]))
CAM2RECEIVER = transform_from(np.eye(3), np.array([0.0, 0.05, -0.005]))
BOARD_POINTS = np.array([[x, y, 0.0] for x in np.linspace(-0.15, 0.15, 5) for y in np.linspace(-0.1, 0.1, 4)])


def _true_cam2world() -> np.ndarray:
    board2cam = transform_from(rot.matrix_from_quat(rot.quat_from_rotvec(np.array([0.2, 0.1, 0.0]))),
                               np.array([0.01, -0.02, 0.5]))
    return BOARD2WORLD @ invert_transform(board2cam)


def _landmarks(cam2world: np.ndarray, noise_px: float, rng) -> Landmarks:
    pixels = CAMERA.project_from(invert_transform(cam2world) @ BOARD2WORLD, BOARD_POINTS)
    pixels = pixels + rng.normal(0, noise_px, pixels.shape) if noise_px else pixels
    return Landmarks(np.zeros(len(pixels), int), BOARD_POINTS.copy(), pixels.astype(float), [])


def _receiver(cam2world: np.ndarray) -> np.ndarray:
    return (cam2world @ invert_transform(CAM2RECEIVER))[:3, 3]


def _reading(cam2world: np.ndarray, offset_m) -> FrameReading:
    receiver2world = cam2world @ invert_transform(CAM2RECEIVER)
    q = rot.quat_from_matrix(receiver2world[:3, :3])
    return FrameReading(receiver2world[:3, 3] + np.asarray(offset_m, float), q, OK)


def test_landmark_receiver_is_exact_without_noise_and_none_without_a_whole_tag():
    rng = np.random.default_rng(0)
    truth = _true_cam2world()
    # a seed off by ~1.4 cm and ~0.8 deg, as a distorted tracker gives
    seed = transform_from(truth[:3, :3] @ rot.matrix_from_quat(rot.quat_from_rotvec(np.array([0.01, 0.0, -0.01]))),
                          truth[:3, 3] + [0.01, -0.005, 0.008])
    position, cov = landmark_receiver(seed, _landmarks(truth, 0.0, rng), BOARD2WORLD, CAMERA, CAM2RECEIVER)
    np.testing.assert_allclose(position, _receiver(truth), atol=1e-7)
    assert cov.shape == (3, 3) and np.all(np.linalg.eigvalsh(cov) > 0)
    few = _landmarks(truth, 0.0, rng)
    few = Landmarks(few.tag_ids[:3], few.board_points[:3], few.pixels[:3], [])
    assert landmark_receiver(seed, few, BOARD2WORLD, CAMERA, CAM2RECEIVER) is None


def test_landmark_receiver_covariance_covers_its_error():
    """At 0.5 px corner noise (above the floor) the 95 % radius from the PnP covariance holds
    for >= 95 % of frames and is not wildly loose (the median error is at least a sixth of it)."""
    rng = np.random.default_rng(1)
    truth = _true_cam2world()
    err, radius = [], []
    for _ in range(300):
        position, cov = landmark_receiver(truth, _landmarks(truth, 0.5, rng), BOARD2WORLD, CAMERA, CAM2RECEIVER)
        err.append(np.linalg.norm(position - _receiver(truth)))
        radius.append(CHI3_95 * np.sqrt(np.linalg.eigvalsh(cov)[-1]))
    err, radius = np.array(err), np.array(radius)
    assert np.mean(err <= radius) >= 0.95
    assert np.median(err) >= np.median(radius) / 6


def test_raw_tracker_flag_uses_the_fixed_tolerance_and_records_it_without_a_warning():
    rng = np.random.default_rng(2)
    truth = _true_cam2world()
    lines = []
    flag = DistortionFlag(None, "raw", CAM2RECEIVER, BOARD2WORLD, CAMERA, warn=lines.append)
    assert lines == []  # a run without a model asked for no correction: nothing to rebuild
    landmarks = _landmarks(truth, 0.1, rng)
    clean = flag.check(_reading(truth, [0.001, 0.0, 0.0]), landmarks)
    assert not clean.flagged and clean.bound_m == NO_BOUND_TRACKER_M
    assert clean.threshold_m == pytest.approx(clean.bound_m + clean.landmark95_m)
    assert clean.disagreement_m == pytest.approx(0.001, abs=clean.landmark95_m)
    moved = flag.check(_reading(truth, [0.0, 0.006, 0.0]), landmarks)
    assert moved.flagged and moved.disagreement_m == pytest.approx(0.006, abs=moved.landmark95_m)
    assert flag.check(FrameReading.missing("dropout"), landmarks) is None
    assert flag.check(_reading(truth, [0, 0, 0]), Landmarks(np.zeros(0, int), np.zeros((0, 3)), np.zeros((0, 2)), [])) is None
    assert lines == []
    assert flag.record()["bound"] is False and flag.record()["fixed_tracker_bound_mm"] == 3.0


def test_crossing_delays_and_score():
    bad = np.array([0, 0, 1, 1, 1, 0, 1, 1, 0, 1], bool)
    flagged = np.array([0, 1, 0, 1, 1, 0, 0, 0, 0, 1], bool)
    assert crossing_delays(bad, flagged) == [1, 3, 0]  # the stretch at 6-7 is never flagged: its length + 1
    assert crossing_delays([True, True], [False, True]) == [1]  # a run that starts bad crosses at frame 0
    err = np.where(bad, 2 * TRUE_ERROR_M, TRUE_ERROR_M / 2)
    err[0] = np.nan  # no truth for this frame: not scored
    s = score(err, flagged)
    assert s["frames_bad"] == 6 and s["frames_good"] == 3 and s["frames_scored"] == 9
    assert s["sensitivity"] == pytest.approx(3 / 6) and s["specificity"] == pytest.approx(2 / 3)
    assert s["crossings"] == 3 and s["crossings_late"] == 1 and s["frames_late_max"] == 3
    assert score([0.001, 0.002], [False, False])["sensitivity"] is None


def test_static_lab_run_flags_no_distortion(sim_run):
    """The shared short run in the static lab, whose model fits it: no frame is flagged."""
    _, out, result = sim_run
    d = result["distortion_flag"]
    assert d["model"] == "lut" and d["bound"] is True and d["frames_tested"] > 0
    assert d["frames_flagged"] == 0 and result["faults"]["frames_flagged"]["distortion"] == 0
    assert d["truth"]["frames_bad"] == 0 and d["truth"]["specificity"] == 1.0
    assert d["frames_tested"] + d["frames_untested"] == result["n_frames"]


def test_model_without_a_bound_flags_with_the_fixed_tolerance(sim_run, tmp_path, ctx, capsys):
    model = load_model(sim_run[1] / "source" / "calib" / "lut.npz")
    model.bound = None
    save_model(model, tmp_path / "nobound.npz")
    config = PipelineConfig.simulated("unc-lab", models={"lut": str(tmp_path / "nobound.npz")}, n_frames=6,
                                      size=(320, 240), variants=["lut"], record=False)
    result = run_pipeline(config, tmp_path / "run", show_progress=False, ctx=ctx)
    err = capsys.readouterr().err
    assert err.count("distortion flag: model 'lut' has no error bound") == 1
    d = result["distortion_flag"]
    assert d["bound"] is False and d["fixed_tracker_bound_mm"] == 3.0 and d["frames_flagged"] == 0
    assert d["threshold_mm"]["mean"] > 3.0


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_cart_wheeled_in_is_flagged_in_time(tmp_path, ctx):
    """600 frames (320x240, one variant: the flag's figures do not depend on the others) in the
    lab where the steel cart arrives at 6-12 s: frames whose TRUE corrected error exceeds 5 mm
    are flagged with sensitivity and specificity >= 90 %, at most one frame late
    (benchmarks/RESULTS.md "Dynamic-distortion flag" has the 640x480 figures)."""
    config = PipelineConfig.simulated("unc-lab-cart-arrives", n_frames=600, size=(320, 240), variants=["lut"],
                                      record=False)
    result = run_pipeline(config, tmp_path, show_progress=False, ctx=ctx)
    d = result["distortion_flag"]
    t = d["truth"]
    assert d["bound"] is True and d["frames_tested"] == 600
    assert t["frames_bad"] >= 200 and t["frames_good"] >= 200  # both sides measured on hundreds of frames
    assert t["sensitivity"] >= 0.9 and t["specificity"] >= 0.9
    assert t["crossings"] >= 1 and t["frames_late_max"] <= 1
    assert result["faults"]["frames_flagged"]["distortion"] == d["frames_flagged"]
    with open(tmp_path / "registration_frames.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    flagged = [int(r["frame"]) for r in rows if "distortion" in r["flags"].split(";")]
    assert len(flagged) == d["frames_flagged"]
    assert min(flagged) > 150  # nothing before the cart comes near (it crosses 5 mm at ~frame 239)
    assert json.loads((tmp_path / "registration.json").read_text())["distortion_flag"]["truth"] == t
