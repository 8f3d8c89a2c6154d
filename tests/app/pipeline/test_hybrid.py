import numpy as np
from numpy.testing import assert_allclose

from arreg.app.pipeline.hybrid import Landmarks, correction_landmarks, hybrid_pose, pnp_pose, rays_cam, vision_pose
from arreg.app.pipeline.rig import Rig
from arreg.calib import rotations as rot
from arreg.calib.transforms import invert_transform, transform_from
from arreg.tracking.camera.model import CameraModel
from arreg.tracking.landmarks.apriltags import TagDetection
from arreg.tracking.landmarks.layout import load_fixture

FIXTURE = load_fixture()
RIG = Rig.default()
CAMERA = CameraModel.from_fov(640, 480, 60, dist=(-0.05, 0.01, 0, 0, 0))


def _true_pose():
    _, cam2world = RIG.camera_trajectory(1.0, rate_hz=10)
    return cam2world[3]


def _detections(cam2world, noise_px=0.0, rng=None):
    board2cam = invert_transform(cam2world) @ RIG.board2world
    out = []
    for tag_id in FIXTURE.tag_ids:
        px = CAMERA.project_from(board2cam, FIXTURE.tag_corners(tag_id))
        if noise_px:
            px = px + rng.normal(0, noise_px, px.shape)
        out.append(TagDetection(tag_id, px, px.mean(0), 100.0, 0))
    return out


def _turned(cam2world, deg, axis=(0.3, -0.8, 0.5)):
    a = np.asarray(axis) / np.linalg.norm(axis)
    r = rot.matrix_from_quat(rot.quat_from_rotvec(a * np.radians(deg)))
    return transform_from(r @ cam2world[:3, :3], cam2world[:3, 3])


def _angle_deg(a, b):
    return float(rot.angle_between_deg(rot.quat_from_matrix(a[:3, :3]), rot.quat_from_matrix(b[:3, :3])))


def test_held_out_and_edge_tags_are_not_used_for_correction():
    dets = _detections(_true_pose())
    lm = correction_landmarks(dets, FIXTURE, CAMERA, holdout_tags=(1, 4))
    assert sorted(set(lm.tag_ids)) == [0, 2, 3, 5] and len(lm) == 16
    edge = TagDetection(0, np.array([[1.0, 5], [30, 5], [30, 40], [1, 40]]), np.zeros(2), 100.0, 0)
    assert len(correction_landmarks([edge], FIXTURE, CAMERA, ())) == 0


def test_hybrid_recovers_orientation_exactly_when_position_is_right():
    truth = _true_pose()
    lm = correction_landmarks(_detections(truth), FIXTURE, CAMERA, (1, 4))
    fixed = hybrid_pose(_turned(truth, 2.0), lm, RIG.board2world, CAMERA)
    assert _angle_deg(fixed, truth) < 1e-6
    assert_allclose(fixed[:3, 3], truth[:3, 3])


def test_hybrid_with_one_landmark_puts_its_ray_through_it():
    truth = _true_pose()
    lm = correction_landmarks(_detections(truth), FIXTURE, CAMERA, (1, 4))
    one = Landmarks(lm.tag_ids[:1], lm.board_points[:1], lm.pixels[:1], lm.detections[:1])
    fixed = hybrid_pose(_turned(truth, 2.0), one, RIG.board2world, CAMERA)
    world = RIG.board2world[:3, :3] @ one.board_points[0] + RIG.board2world[:3, 3]
    ray = fixed[:3, :3] @ rays_cam(one.pixels, CAMERA)[0]
    d = world - fixed[:3, 3]
    # atan2(|a x b|, a . b): arccos of a cosine this close to 1 has a floor of ~1e-6 deg itself
    assert np.degrees(np.arctan2(np.linalg.norm(np.cross(ray, d)), ray @ d)) < 1e-6
    assert _angle_deg(fixed, truth) < 2.0  # the twist about the ray stays the tracker's


def test_zero_landmarks_keep_the_tracker_pose():
    est = _turned(_true_pose(), 2.0)
    empty = Landmarks(np.zeros(0, int), np.zeros((0, 3)), np.zeros((0, 2)), [])
    assert_allclose(hybrid_pose(est, empty, RIG.board2world, CAMERA), est)
    assert pnp_pose(est, empty, RIG.board2world, CAMERA) is None
    assert vision_pose(empty, FIXTURE, RIG.board2world, CAMERA) is None


def test_pnp_and_vision_recover_the_full_pose(rng):
    truth = _true_pose()
    lm = correction_landmarks(_detections(truth, 0.05, rng), FIXTURE, CAMERA, (1, 4))
    seed = _turned(truth, 2.0)
    seed[:3, 3] += [0.006, -0.004, 0.003]
    for pose in (pnp_pose(seed, lm, RIG.board2world, CAMERA), vision_pose(lm, FIXTURE, RIG.board2world, CAMERA)):
        assert _angle_deg(pose, truth) < 0.05
        assert np.linalg.norm(pose[:3, 3] - truth[:3, 3]) < 0.001


def test_hybrid_absorbs_position_error_into_orientation():
    # The paper's caveat: a position error is traded for an orientation error that fits the landmarks.
    truth = _true_pose()
    lm = correction_landmarks(_detections(truth), FIXTURE, CAMERA, (1, 4))
    est = truth.copy()
    est[:3, 3] += [0.005, 0.0, 0.0]
    fixed = hybrid_pose(est, lm, RIG.board2world, CAMERA)
    assert _angle_deg(fixed, truth) > 0.1
    err = {name: np.median(np.linalg.norm(CAMERA.project_from(invert_transform(m) @ RIG.board2world,
                                                              lm.board_points) - lm.pixels, axis=1))
           for name, m in (("before", est), ("after", fixed))}
    assert err["before"] > 3.0 and err["after"] < err["before"] / 2


def test_rig_stations_see_the_board_from_the_front(rng):
    r2t, cam2world = RIG.station_poses(12, rng)
    np.testing.assert_allclose(r2t @ RIG.cam2receiver, cam2world, atol=1e-12)
    for m in cam2world:
        board2cam = invert_transform(m) @ RIG.board2world
        px = CAMERA.project_from(board2cam, np.zeros((1, 3)))[0]
        assert board2cam[2, 3] > 0.3 and np.all((px > 0) & (px < CAMERA.size))
        assert board2cam[:3, 2] @ board2cam[:3, 3] < 0  # the printed face looks at the camera
