import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.calib import rotations as rot
from arreg.calib.errors import InputError
from arreg.calib.transforms import invert_transform, pq_from_transform
from arreg.tracking.camera.frame_sources import Frame
from arreg.tracking.camera.stations import interpolate_pose, stations_from_recording
from arreg.tracking.readings import TrackerReadings


def test_interpolate_pose_midway_and_outside():
    t = np.array([0.0, 1.0])
    p = np.array([[0, 0, 0], [0.1, 0, 0.2]])
    q = np.array([rot.IDENTITY_WXYZ, rot.quat_from_rotvec([0, 0, 0.4])])
    m = interpolate_pose(t, p, q, 0.25)
    pos, quat = pq_from_transform(m)
    assert_allclose(pos, [0.025, 0, 0.05])
    assert_allclose(rot.rotvec_from_quat(quat), [0, 0, 0.1], atol=1e-12)
    assert interpolate_pose(t, p, q, 1.5) is None and interpolate_pose(t, p, q, -0.1) is None


@pytest.mark.gl
def test_stations_from_a_recording(tmp_path):
    from arreg.app.render.lab_scene import look_at
    from arreg.app.render.sim_camera import SimulatedCamera
    from arreg.tracking.camera.model import CameraModel
    from arreg.tracking.landmarks.layout import load_fixture

    fixture = load_fixture()
    sim = SimulatedCamera(CameraModel.from_fov(640, 480, 60), fixture)
    cam2receiver = np.eye(4)
    views = [look_at([x, -0.3, 1.3], [0, 0, 0.75]) for x in (-0.1, 0.0, 0.1)]
    # a log at 100 Hz holding each station's true pose for the frame's time
    fps = 10.0
    t = np.arange(0, 0.3, 0.01)
    r2t = np.array([invert_transform(views[min(int(ti * fps), 2)]) @ cam2receiver for ti in t])
    p, q = pq_from_transform(r2t)
    log = TrackerReadings(t, np.zeros(len(t), int), p, q)
    frames = [Frame(i, i / fps, sim.render_ideal(v)) for i, v in enumerate(views)]
    stations, used = stations_from_recording(frames, log, fixture, sim.camera, video_start_s=0.0)
    assert used == [0, 1, 2]
    assert_allclose(stations[1].receiver2transmitter, invert_transform(views[1]), atol=1e-9)
    assert stations[0].object_points.shape == (24, 3) and stations[0].image_points.shape == (24, 2)
    # frame times from frame_times.csv win over the video's own (here deliberately wrong: all 0)
    still = [Frame(i, 0.0, f.image) for i, f in enumerate(frames)]
    by_file, used = stations_from_recording(still, log, fixture, sim.camera, frame_times_s=np.arange(2) / fps + 0.05)
    assert used == [0, 1]  # the third frame has no time: skipped
    assert_allclose(by_file[1].receiver2transmitter, invert_transform(views[1]), atol=1e-9)
    with pytest.raises(InputError, match="at least 2 records"):
        stations_from_recording(frames, log[:1], fixture, sim.camera)
