"""Detector accuracy against the renderer's truth, and the fixture's pose frame."""
import numpy as np
import pytest

from arreg.app.render.lab_scene import look_at
from arreg.app.render.sensor import SensorModel
from arreg.app.render.sim_camera import SimulatedCamera
from arreg.calib.hand_eye import residuals_between
from arreg.calib.transforms import transform_from
from arreg.tracking.camera.model import CameraModel
from arreg.tracking.landmarks.apriltags import TagDetector
from arreg.tracking.landmarks.board_pose import board_pose, tag_pose
from arreg.tracking.landmarks.circles import circle_centres, detect_circles
from arreg.tracking.landmarks.layout import load_fixture

pytestmark = pytest.mark.gl


@pytest.fixture(scope="module")
def sim(ctx):
    cam = CameraModel.from_fov(640, 480, 60, dist=(-0.1, 0.02, 0.0, 0.0, 0.0))
    return SimulatedCamera(cam, load_fixture(), SensorModel(blur_sigma_px=0.6, read_noise=2.0, shot_noise=0.05), ctx=ctx)


@pytest.fixture(scope="module")
def detector():
    return TagDetector()


def test_corner_rms_vs_rendered_truth(sim, detector):
    rng = np.random.default_rng(1)
    errors, sizes = [], []
    for world2cam in sim.board_views(6, rng, distance_m=(0.3, 0.42), max_tilt_deg=35):
        frame = sim.capture(world2cam, rng)
        for det in detector.detect(frame, sim.camera):
            truth = sim.true_tag_corners(world2cam, det.tag_id)
            side = np.linalg.norm(np.roll(truth, -1, axis=0) - truth, axis=1).min()
            if side >= 80 and np.all((truth > 2) & (truth < [638, 478])):
                errors.append(det.corners_px - truth)
                sizes.append(side)
    e = np.concatenate(errors)
    rms = float(np.sqrt(np.mean(np.sum(e ** 2, axis=1))))
    bias = e.mean(axis=0)
    print(f"AprilTag corner RMS {rms:.3f} px, bias ({bias[0]:+.3f}, {bias[1]:+.3f}) px over {len(errors)} tags "
          f"of {min(sizes):.0f}-{max(sizes):.0f} px at 640x480 (blur 0.6 px, noise)")
    assert len(errors) >= 10
    assert rms <= 0.1
    assert np.all(np.abs(bias) < 0.05)  # the -0.5 px shift is applied


def test_tag_pose_frame_matches_the_fixture(sim, detector):
    # IPPE_SQUARE on detected corners must give the layout's tag frame: board frame moved to the tag centre.
    world2cam = look_at([0.05, -0.25, 1.25], [0.0, 0.0, 0.75])
    dets = detector.detect(sim.capture(world2cam, np.random.default_rng(2)), sim.camera)
    assert [d.tag_id for d in dets] == sim.fixture.tag_ids
    for det in dets:
        tag2cam, rms = tag_pose(det, sim.fixture.tag_size_m, sim.camera)
        c = sim.fixture.tag_centres_m[det.tag_id]
        truth = sim.board2cam(world2cam) @ transform_from(np.eye(3), [c[0], c[1], 0.0])
        res = residuals_between(tag2cam[None], truth[None])
        assert res.rotation_deg[0] < 1.0 and res.translation_m[0] < 2e-3, det.tag_id
        assert rms < 0.3


def test_board_pose_and_rms(sim, detector):
    rng = np.random.default_rng(3)
    for world2cam in sim.board_views(3, rng):
        dets = detector.detect(sim.capture(world2cam, rng), sim.camera)
        bp = board_pose(dets, sim.fixture, sim.camera)
        res = residuals_between(bp.board2cam[None], sim.board2cam(world2cam)[None])
        assert res.rotation_deg[0] < 0.1 and res.translation_m[0] < 1e-3
        assert 0 < bp.rms_px < 0.2
        assert bp.object_points.shape == (4 * len(bp.ids), 3)


def test_board_pose_needs_tags(sim):
    assert board_pose([], sim.fixture, sim.camera) is None


def test_single_tag_board_pose(sim, detector):
    world2cam = look_at([0.05, -0.25, 1.25], [0.0, 0.0, 0.75])
    dets = detector.detect(sim.capture(world2cam, np.random.default_rng(4)), sim.camera)[:1]
    bp = board_pose(dets, sim.fixture, sim.camera)
    res = residuals_between(bp.board2cam[None], sim.board2cam(world2cam)[None])
    assert res.rotation_deg[0] < 1.0 and res.translation_m[0] < 3e-3


def test_circle_landmarks(sim):
    world2cam = look_at([0.05, -0.25, 1.25], [0.0, 0.0, 0.75])
    frame = sim.capture(world2cam, np.random.default_rng(5))
    found = detect_circles(frame, sim.fixture)
    truth = sim.camera.project_from(sim.board2cam(world2cam), circle_centres(sim.fixture))
    assert sorted(d.index for d in found) == [0, 1, 2, 3]
    for d in found:
        assert np.linalg.norm(d.centre_px - truth[d.index]) < 0.3


def test_no_tags_in_an_empty_frame(detector):
    assert detector.detect(np.full((120, 160), 128, np.uint8)) == []
