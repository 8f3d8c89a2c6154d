"""Which correction models a run needs: none for the model-free variants, a named one from the folder."""
import json

import numpy as np
import pytest

from arreg.app.pipeline.config import PipelineConfig, resolve_calib_dir
from arreg.app.pipeline.models import load_models
from arreg.app.pipeline.variants import MODEL_FREE_VARIANTS, default_variants, model_bases
from arreg.calib.errors import InputError
from arreg.calib.pose_json import pose_to_json
from arreg.tracking.camera.model import CameraModel


@pytest.fixture
def calib_dir(tmp_path):
    """A calibration folder with camera.json and head_camera.json and no model."""
    m = pose_to_json(np.eye(4))
    (tmp_path / "head_camera.json").write_text(json.dumps({"cam2receiver": m, "board2transmitter": m}))
    (tmp_path / "camera.json").write_text(json.dumps(CameraModel.from_fov(640, 480, 60).to_dict()))
    return tmp_path


def _recording(calib, **kw):
    return resolve_calib_dir(PipelineConfig(source="recording", video="v.mkv", tracker_log="l.csv", **kw), calib)


def test_default_variants_follow_the_source_and_models():
    assert default_variants("sim", []) == ["raw", "lut", "lut+vision", "truth"]
    assert default_variants("recording", []) == list(MODEL_FREE_VARIANTS)
    assert set(MODEL_FREE_VARIANTS) == {"raw", "vision", "raw+vision", "raw+pnp"}
    assert default_variants("live", ["lut", "orient"]) == ["raw", "lut", "lut+vision", "orient", "orient+vision"]
    assert model_bases(["raw", "vision", "raw+pnp", "truth", "lut+vision", "lut", "orient+pnp"]) == ["lut", "orient"]


def test_a_folder_without_models_runs_the_model_free_variants(calib_dir):
    c = _recording(calib_dir)
    assert c.models == {} and c.variant_names() == list(MODEL_FREE_VARIANTS)
    assert load_models(c, source=None) == {}
    explicit = c.with_(variants=["raw", "vision", "raw+vision", "raw+pnp"])
    assert load_models(explicit, source=None) == {}


def test_a_folder_with_a_model_defaults_to_it(calib_dir):
    (calib_dir / "lut.npz").write_bytes(b"")  # only listed here, never loaded
    c = _recording(calib_dir)
    assert c.models == {"lut": str(calib_dir / "lut.npz")} and c.variant_names() == ["raw", "lut", "lut+vision"]


@pytest.mark.parametrize("variants, named", [(["raw", "lut+vision"], "lut+vision"), (["orient"], "orient")])
def test_a_variant_naming_a_missing_model_names_it_and_the_folder(calib_dir, variants, named):
    c = _recording(calib_dir, variants=variants)
    with pytest.raises(InputError) as info:
        load_models(c, source=None)
    msg = str(info.value)
    assert msg.startswith(str(calib_dir)) and f"variant {named!r}" in msg and f"{named.split('+')[0]}.npz" in msg
    assert "\n" not in msg


def test_a_model_named_without_a_file_outside_simulation_is_an_error():
    c = PipelineConfig(source="recording", models={"lut": None}, variants=["lut"])
    with pytest.raises(InputError, match="variant 'lut'.*no model file given"):
        load_models(c, source=None)
    assert load_models(c.with_(variants=["raw", "vision"]), source=None) == {}  # unused: not needed
