import json

import numpy as np
import pytest

from arreg.app.pipeline.config import PipelineConfig, load_config, load_transform, parse_size, resolve_calib_dir
from arreg.app.pipeline.variants import parse_variant
from arreg.calib.errors import InputError
from arreg.calib.pose_json import pose_to_json
from arreg.tracking.camera.model import CameraModel


def test_toml_and_json_files_round_trip(tmp_path):
    (tmp_path / "p.toml").write_text('variants = ["raw", "lut+vision"]\nn_frames = 12\nsize = "1280x720"\n'
                                     'dropouts = [[1.0, 0.5]]\n[models]\nlut = "x.npz"\n')
    c = load_config(tmp_path / "p.toml")
    assert c.variants == ["raw", "lut+vision"] and c.size == (1280, 720) and c.dropouts == [(1.0, 0.5)]
    (tmp_path / "p.json").write_text(json.dumps(c.to_dict()))
    assert load_config(tmp_path / "p.json") == c


@pytest.mark.parametrize("text, match", [
    ("frames = 3\n", "unknown pipeline setting"),
    ('size = "big"\n', "WIDTHxHEIGHT"),
    ("n_frames = 0\n", "n_frames"),
    ('source = "tape"\n', "source must be"),
    ("cam2receiver = [[1, 0], [0, 1]]\n", "4x4"),
    ("cam2receiver = [[2,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]\n", "rigid"),
    ("n_frames = \n", "not TOML"),
])
def test_bad_configuration_is_one_clear_input_error(tmp_path, text, match):
    (tmp_path / "p.toml").write_text(text)
    with pytest.raises(InputError, match=match):
        load_config(tmp_path / "p.toml")


def test_size_parsing():
    assert parse_size("640x480") == (640, 480) and parse_size([1280, 720]) == (1280, 720)
    with pytest.raises(InputError, match="WIDTHxHEIGHT"):
        parse_size("640*480")


def test_transforms_from_head_camera_json(tmp_path):
    m = np.eye(4)
    m[:3, 3] = [0.1, 0.2, 0.3]
    (tmp_path / "h.json").write_text(json.dumps({"cam2receiver": pose_to_json(m)}))
    np.testing.assert_allclose(load_transform(tmp_path / "h.json", "cam2receiver"), m)
    with pytest.raises(InputError, match="board2transmitter.*missing"):
        load_transform(tmp_path / "h.json", "board2transmitter")


def test_calib_dir_needs_its_files(tmp_path):
    with pytest.raises(InputError, match="head_camera.json.*missing"):
        resolve_calib_dir(PipelineConfig(), tmp_path)
    m = pose_to_json(np.eye(4))
    (tmp_path / "head_camera.json").write_text(json.dumps({"cam2receiver": m, "board2transmitter": m}))
    with pytest.raises(InputError, match="camera.json.*missing"):
        resolve_calib_dir(PipelineConfig(), tmp_path)
    camera = CameraModel.from_fov(640, 480, 60)
    (tmp_path / "head_camera.json").write_text(json.dumps({"cam2receiver": m, "board2transmitter": m,
                                                           "camera": camera.to_dict()}))
    c = resolve_calib_dir(PipelineConfig(), tmp_path)  # the head-camera result carries its camera
    assert c.files["camera"] == str(tmp_path / "head_camera.json") and c.files["calib"] == str(tmp_path)
    assert c.models == {}  # no *.npz: nothing to correct with, which the model-free variants do not need
    np.testing.assert_array_equal(c.camera.K, camera.K)
    with pytest.raises(InputError, match="no such calibration folder"):
        resolve_calib_dir(PipelineConfig(), tmp_path / "nope")


def test_variant_names():
    assert parse_variant("lut+vision", ["lut"]).mode == "vision"
    assert parse_variant("orient+pnp", ["lut", "orient"]).base == "orient"
    assert parse_variant("raw+vision", []).base == "raw"
    with pytest.raises(ValueError, match="unknown base 'poly'"):
        parse_variant("poly", ["lut"])
    with pytest.raises(ValueError, match="unknown refinement 'magic'"):
        parse_variant("lut+magic", ["lut"])
