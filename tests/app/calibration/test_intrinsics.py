"""The intrinsics workflow on rendered views, a video and an image folder of the fixture."""
import numpy as np
import pytest

from arreg.app.calibration.intrinsics import calibrate_camera, folder_views, rendered_views, video_views
from arreg.tracking.camera.model import load_camera
from arreg.tracking.landmarks.layout import load_fixture

pytestmark = pytest.mark.gl


def test_rendered_views_calibrate_to_the_truth(tmp_path):
    fixture = load_fixture()
    result = calibrate_camera(rendered_views(fixture, 8, seed=0), fixture, seed=0, command="arreg test")
    doc = result.to_json()
    assert doc["rms_px"] < 0.2 and doc["frames_read"] == 8 and doc["passes"] == 2
    assert max(abs(e) for e in doc["truth"]["focal_error_pct"]) < 0.5
    assert set(doc["std"]) >= {"fx", "fy", "cx", "cy", "k1"}
    assert doc["provenance"]["command"] == "arreg test" and doc["provenance"]["inputs"] == {}
    result.save(tmp_path / "camera.json")
    assert load_camera(tmp_path / "camera.json").size == (640, 480)
    assert doc["fixture"] == fixture.record() and doc["fixture"]["file"] == "board.toml"


def test_rendered_views_of_the_a4_board_calibrate_to_the_truth():
    """A smaller board with fewer, smaller tags (5 of 40 mm) still recovers the simulator's intrinsics."""
    from arreg.tracking.resources import ASSETS_DIR

    fixture = load_fixture(ASSETS_DIR / "fixtures" / "board-a4.toml")
    result = calibrate_camera(rendered_views(fixture, 8, seed=0), fixture, seed=0)
    doc = result.to_json()
    assert doc["rms_px"] < 0.2 and len(result.fit.per_view_rms_px) == 8
    assert max(abs(e) for e in doc["truth"]["focal_error_pct"]) < 0.5
    assert doc["fixture"]["file"] == "board-a4.toml" and doc["fixture"]["sha256"] == fixture.sha256


def test_calibrate_camera_from_a_video_and_an_image_folder(tmp_path):
    import cv2

    from arreg.app.render.head_rig import HeadRig
    from arreg.app.render.sim_camera import SimulatedCamera

    rig = HeadRig.from_toml()
    fixture = load_fixture()
    sim = SimulatedCamera(rig.camera, fixture, rig.sensor)
    rng = np.random.default_rng(3)
    frames = [sim.capture(v, rng) for v in sim.board_views(8, rng, distance_m=(0.4, 0.7), max_tilt_deg=45)]
    video = tmp_path / "board.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"FFV1"), 30, rig.camera.size)
    (tmp_path / "img").mkdir()
    for i, f in enumerate(frames):
        writer.write(f[..., ::-1].copy())
        cv2.imwrite(str(tmp_path / "img" / f"{i:02d}.png"), f[..., ::-1])
    writer.release()
    for views in (video_views(video), folder_views(tmp_path / "img")):
        out = tmp_path / "cam.json"
        result = calibrate_camera(views, fixture, inputs={"video": views.path})
        result.save(out)
        cam = load_camera(out)
        assert abs(cam.K[0, 0] / rig.camera.K[0, 0] - 1) < 0.005
        assert result.truth is None and "truth" not in result.to_json()
    # a video is hashed into the provenance; a folder is not a file
    assert set(calibrate_camera(video_views(video, every=2), fixture, inputs={"video": video}).provenance["inputs"]) == {"video"}
