"""The fixture of a run on a calibration folder: the recorded one, --fixture over it, and the hold-out tags."""
import json
import shutil

import numpy as np
import pytest

from arreg.app.pipeline.config import PipelineConfig, config_summary, resolve_calib_dir
from arreg.calib.errors import InputError
from arreg.calib.pose_json import pose_to_json
from arreg.tracking.camera.model import CameraModel
from arreg.tracking.landmarks.layout import DEFAULT_FIXTURE, load_fixture
from arreg.tracking.resources import ASSETS_DIR

A4 = ASSETS_DIR / "fixtures" / "board-a4.toml"


def _calib(d, head_fixture=None, camera_fixture=None):
    m = pose_to_json(np.eye(4))
    head = {"cam2receiver": m, "board2transmitter": m}
    camera = CameraModel.from_fov(640, 480, 60).to_dict()
    if head_fixture is not None:
        head["fixture"] = load_fixture(head_fixture).record()
    if camera_fixture is not None:
        camera["fixture"] = load_fixture(camera_fixture).record()
    (d / "head_camera.json").write_text(json.dumps(head))
    (d / "camera.json").write_text(json.dumps(camera))
    return d


def _resolve(calib, config=None):
    warnings = []
    c = resolve_calib_dir(config or PipelineConfig(source="recording"), calib, warn=warnings.append)
    return c, warnings


def test_the_fixture_recorded_in_the_results_is_used(tmp_path):
    c, warnings = _resolve(_calib(tmp_path, A4, A4))
    assert c.fixture.source == str(A4) and c.fixture.tag_ids == [10, 11, 12, 13, 14] and warnings == []
    assert c.held_out_tags() == (12,) and config_summary(c)["fixture"]["sha256"] == load_fixture(A4).sha256


def test_older_results_without_a_fixture_mean_the_packaged_board(tmp_path):
    c, warnings = _resolve(_calib(tmp_path))
    assert c.fixture == load_fixture(DEFAULT_FIXTURE) and warnings == []


def test_fixture_option_wins_with_one_warning_naming_both(tmp_path):
    calib = _calib(tmp_path, A4)
    c, warnings = _resolve(calib, PipelineConfig(source="recording", fixture=str(DEFAULT_FIXTURE)))
    assert c.fixture.source == str(DEFAULT_FIXTURE) and len(warnings) == 1
    assert str(DEFAULT_FIXTURE) in warnings[0] and str(A4) in warnings[0]
    assert str(calib / "head_camera.json") in warnings[0] and "\n" not in warnings[0]
    c, warnings = _resolve(calib, PipelineConfig(source="recording", fixture=str(A4)))  # the same board: quiet
    assert c.fixture.source == str(A4) and warnings == []


def test_results_made_on_different_boards_warn(tmp_path):
    c, warnings = _resolve(_calib(tmp_path, A4, DEFAULT_FIXTURE))
    assert c.fixture.source == str(A4) and len(warnings) == 1 and "camera.json" in warnings[0]


def test_a_recorded_fixture_that_is_gone_is_one_line_naming_it(tmp_path):
    copy = tmp_path / "mine.toml"
    shutil.copy(A4, copy)
    calib = _calib(tmp_path, copy)
    copy.unlink()
    with pytest.raises(InputError) as info:
        _resolve(calib)
    msg = str(info.value)
    assert msg.startswith(f"{calib / 'head_camera.json'}: fixture: recorded fixture {copy}") and "--fixture" in msg
    c, _ = _resolve(calib, PipelineConfig(source="recording", fixture=str(A4)))  # --fixture: fine again
    assert c.fixture.source == str(A4)


def test_a_recorded_fixture_edited_since_warns(tmp_path):
    copy = tmp_path / "mine.toml"
    shutil.copy(A4, copy)
    calib = _calib(tmp_path, copy)
    copy.write_text(A4.read_text() + "\n# edited\n")
    c, warnings = _resolve(calib)
    assert c.fixture.source == str(copy) and len(warnings) == 1 and "changed since" in warnings[0]


def test_hold_out_tags_default_to_the_fixture_and_are_checked_against_it():
    assert PipelineConfig().held_out_tags() == (1, 4)
    c = PipelineConfig(fixture=str(A4))
    assert c.held_out_tags() == (12,) and c.files["fixture"] == str(A4)
    assert c.with_(holdout_tags=[10, 14]).held_out_tags() == (10, 14)
    with pytest.raises(InputError, match=r"holdout_tags: tag 1 is not on the board board-a4.toml \(its tags: "
                                         r"\[10, 11, 12, 13, 14\]\)"):
        PipelineConfig(fixture=str(A4), holdout_tags=(1, 12))


def test_a_config_file_names_the_fixture(tmp_path):
    from arreg.app.pipeline.config import load_config

    (tmp_path / "p.toml").write_text(f'fixture = "{A4}"\nholdout_tags = [11]\n')
    c = load_config(tmp_path / "p.toml")
    assert c.fixture.tag_ids == [10, 11, 12, 13, 14] and c.held_out_tags() == (11,)
    (tmp_path / "p.json").write_text(json.dumps(c.to_dict()))
    assert load_config(tmp_path / "p.json") == c
    (tmp_path / "bad.toml").write_text('fixture = "nope.toml"\n')
    with pytest.raises(InputError, match="nope.toml: cannot open"):
        load_config(tmp_path / "bad.toml")
