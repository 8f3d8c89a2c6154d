import json

import cv2
import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.calib.errors import InputError
from arreg.tracking.camera.model import CameraModel, load_camera, save_camera
from arreg.tracking.camera.frame_sources import Frame, ImageFolderSource, RenderedSource, VideoFileSource, open_source


def test_from_fov_and_projection():
    cam = CameraModel.from_fov(640, 480, 90)
    assert_allclose(cam.K[0, 0], 320)
    assert_allclose(cam.project([[0, 0, 1], [1, 0, 1]]), [[319.5, 239.5], [639.5, 239.5]])
    world2cam = np.eye(4)
    world2cam[2, 3] = 1.0
    assert_allclose(cam.project_from(world2cam, [[0, 0, 0]]), [[319.5, 239.5]])


def test_json_round_trip(tmp_path):
    cam = CameraModel(np.array([[600, 0.5, 320], [0, 610, 240], [0, 0, 1]]), np.array([-0.2, 0.1, 1e-3, -1e-3, 0.01]), 640, 480)
    save_camera(tmp_path / "cam.json", cam, rms_px=0.1)
    back = load_camera(tmp_path / "cam.json")
    assert_allclose(back.K, cam.K) and assert_allclose(back.dist, cam.dist)
    assert back.size == (640, 480)
    # the intrinsics result file nests the model under "camera"
    (tmp_path / "intr.json").write_text(json.dumps({"camera": cam.to_dict(), "rms_px": 0.1}))
    assert_allclose(load_camera(tmp_path / "intr.json").K, cam.K)


@pytest.mark.parametrize("content, match", [
    ("{", "line 1, column 2: not valid JSON"),
    ("[]", "JSON object"),
    ('{"width": 640, "height": 480, "K": [[1,0,0],[0,1,0]], "dist": [0,0,0,0,0]}', "3x3 matrix"),
    ('{"width": 640, "height": 480, "K": [[0,0,0],[0,1,0],[0,0,1]], "dist": [0,0,0,0,0]}', "positive focal"),
    ('{"width": 640, "height": 480, "K": [[1,0,0],[0,1,0],[0,0,1]], "dist": [0,0,0]}', "4, 5, 8"),
    ('{"width": 640, "height": -1, "K": [[1,0,0],[0,1,0],[0,0,1]], "dist": [0,0,0,0]}', "positive integers"),
    ('{"width": 640, "K": [[1,0,0],[0,1,0],[0,0,1]], "dist": [0,0,0,0]}', "'height': missing"),
    ('{"width": 640, "height": 480, "K": "x", "dist": [0,0,0,0]}', "not numeric|3x3"),
])
def test_bad_camera_files(tmp_path, content, match):
    p = tmp_path / "cam.json"
    p.write_text(content)
    with pytest.raises(InputError, match=match) as info:
        load_camera(p)
    assert str(p) in str(info.value)


def test_missing_and_binary_camera_files(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        load_camera(tmp_path / "none.json")
    (tmp_path / "b.json").write_bytes(b"\xff\xfe\x00")
    with pytest.raises(InputError, match="byte 0: not UTF-8"):
        load_camera(tmp_path / "b.json")


def test_save_is_atomic(tmp_path):
    p = tmp_path / "cam.json"
    p.write_text("old")
    with pytest.raises(TypeError):
        save_camera(p, CameraModel.from_fov(64, 48, 60), bad=object())
    assert p.read_text() == "old"
    assert [x.name for x in tmp_path.iterdir()] == ["cam.json"]


def frames(n=4):
    rng = np.random.default_rng(0)
    return [rng.integers(0, 255, (48, 64, 3), dtype=np.uint8) for _ in range(n)]


def test_image_folder_source(tmp_path):
    imgs = frames()
    for i, img in enumerate(imgs):
        cv2.imwrite(str(tmp_path / f"f{i:03d}.png"), img[..., ::-1])
    (tmp_path / "notes.txt").write_text("not an image")
    src = open_source(tmp_path, fps=10)
    got = list(src)
    assert len(src) == 4
    assert_allclose([f.t_s for f in got], [0, 0.1, 0.2, 0.3])
    for f, img in zip(got, imgs):
        np.testing.assert_array_equal(f.image, img)


def test_video_file_source_ffv1_is_lossless(tmp_path):
    imgs = frames()
    path = tmp_path / "v.avi"
    w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"FFV1"), 30, (64, 48))
    for img in imgs:
        w.write(img[..., ::-1].copy())
    w.release()
    got = list(VideoFileSource(path))
    assert len(got) == 4
    np.testing.assert_array_equal(got[2].image, imgs[2])


def test_bad_sources(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        VideoFileSource(tmp_path / "none.avi")
    (tmp_path / "junk.avi").write_bytes(b"junk" * 10)
    with pytest.raises(InputError, match="not a video"):
        VideoFileSource(tmp_path / "junk.avi")
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match="no images"):
        ImageFolderSource(tmp_path / "empty")


def test_rendered_source_calls_the_renderer_per_pose():
    poses = np.stack([np.eye(4) * (i + 1) for i in range(3)])
    src = RenderedSource(lambda pose: np.full((2, 2, 3), pose[0, 0], np.uint8), poses, fps=30)
    got = list(src)
    assert isinstance(got[0], Frame) and len(src) == 3
    assert [int(f.image[0, 0, 0]) for f in got] == [1, 2, 3]
