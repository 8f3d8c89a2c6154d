import numpy as np
from numpy.testing import assert_allclose

from arreg.app.pipeline.tracker_stream import FrameReading
from arreg.app.pipeline.hybrid import Landmarks
from arreg.app.pipeline.rig import Rig
from arreg.app.pipeline.variants import Variants
from arreg.calib import rotations as rot
from arreg.calib.transforms import transform_from_pq
from arreg.tracking.camera.model import CameraModel
from arreg.tracking.landmarks.layout import load_fixture

RIG = Rig.default()
NO_LANDMARKS = Landmarks(np.zeros(0, int), np.zeros((0, 3)), np.zeros((0, 2)), [])


class ShiftModel:
    """A correction that adds 1 cm in x inside x < 1 m and has no table beyond."""

    def inside(self, p):
        return np.asarray(p)[:, 0] < 1.0

    def inside_one(self, p):
        return bool(self.inside(np.asarray(p)[None])[0])

    def correct_one(self, p, q):
        return np.asarray(p) + [0.01, 0, 0], q


def _variants(names):
    return Variants(names, {"lut": ShiftModel()}, RIG.cam2receiver, RIG.board2world,
                    CameraModel.from_fov(640, 480, 60), load_fixture())


def test_raw_and_model_poses_go_through_cam2receiver():
    p, q = np.array([0.4, 0.0, 0.5]), rot.quat_from_rotvec([0.1, 0.0, 0.0])
    poses = _variants(["raw", "lut", "lut+vision"]).poses(FrameReading(p, q, "ok"), NO_LANDMARKS, None)
    assert_allclose(poses["raw"].cam2world, transform_from_pq(p, q) @ RIG.cam2receiver)
    assert_allclose(poses["lut"].cam2world, transform_from_pq(p + [0.01, 0, 0], q) @ RIG.cam2receiver)
    # no landmarks: the hybrid keeps the table's pose and says so
    assert poses["lut+vision"].status == "no_landmarks"
    assert_allclose(poses["lut+vision"].cam2world, poses["lut"].cam2world)


def test_outside_the_table_and_missing_readings_give_no_pose():
    q = rot.IDENTITY_WXYZ
    poses = _variants(["raw", "lut", "lut+pnp", "truth"]).poses(FrameReading(np.array([1.5, 0, 0.5]), q, "ok"), NO_LANDMARKS, None)
    assert poses["raw"].status == "ok"
    assert poses["lut"].status == "outside_table" and poses["lut"].cam2world is None
    assert poses["lut+pnp"].status == "outside_table"
    assert poses["truth"].status == "no_truth" and poses["truth"].cam2world is None
    nan = np.full(3, np.nan)
    poses = _variants(["raw", "lut+vision", "vision"]).poses(FrameReading(nan, np.full(4, np.nan), "dropout"), NO_LANDMARKS, None)
    assert poses["raw"].status == poses["lut+vision"].status == "dropout"
    assert poses["vision"].status == "no_landmarks"
