import json
import zipfile

import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.calib.correction import build_model, load_model, method_names, save_model
from arreg.calib.correction import model_file
from arreg.calib.errors import InputError


@pytest.fixture(scope="module")
def small(train_world):
    return train_world.subset(np.arange(800))


@pytest.mark.parametrize("method", ["lut", "polynomial", "rbf-thin-plate", "rbf-multiquadric", "physics"])
def test_round_trip_every_method(tmp_path, small, test_world, method):
    model = build_model(method, small, provenance={"receiver_serial": "R7"})
    path = tmp_path / "m.npz"
    save_model(model, path)
    back = load_model(path)
    assert back.method == method and back.metadata["receiver_serial"] == "R7"
    p, q = test_world.tracker_position_m[:50], test_world.tracker_quat_wxyz[:50]
    for a, b in zip(model.correct(p, q), back.correct(p, q)):
        assert_allclose(a, b, atol=1e-12)
    assert method in method_names()


def _rewrite(path, out, header_edit=None, array_edit=None):
    with np.load(path) as npz:
        arrays = {k: npz[k] for k in npz.files}
    header = json.loads(arrays["header"].tobytes())
    if header_edit:
        header_edit(header)
    if array_edit:
        array_edit(arrays)
    arrays["header"] = np.frombuffer(json.dumps(header).encode(), np.uint8)
    np.savez(out, **arrays)


@pytest.fixture
def saved(tmp_path, small):
    path = tmp_path / "lut.npz"
    save_model(build_model("lut", small), path)
    return path


def test_newer_version_rejected(saved, tmp_path):
    out = tmp_path / "new.npz"
    _rewrite(saved, out, header_edit=lambda h: h.update(version=model_file.VERSION + 1))
    with pytest.raises(InputError, match="newer than this arreg"):
        load_model(out)


def test_flipped_array_caught_by_checksum(saved, tmp_path):
    out = tmp_path / "bad.npz"
    def flip(a):
        a["delta_m"] = a["delta_m"].copy()
        a["delta_m"].flat[5] += 1e-3
    _rewrite(saved, out, array_edit=flip)
    with pytest.raises(InputError, match="array delta_m: checksum mismatch"):
        load_model(out)


def test_wrong_grid_rejected(saved, tmp_path):
    out = tmp_path / "grid.npz"
    def shrink(h):
        h["metadata"]["grid"]["shape"][0] += 1
    _rewrite(saved, out, header_edit=shrink)
    with pytest.raises(InputError, match="the grid needs"):
        load_model(out)


def test_truncated_and_foreign_files_rejected(saved, tmp_path):
    cut = tmp_path / "cut.npz"
    cut.write_bytes(saved.read_bytes()[:500])
    with pytest.raises(InputError, match="corrupt or truncated"):
        load_model(cut)
    text = tmp_path / "x.csv"
    text.write_text("sample,source\n")
    with pytest.raises(InputError, match="not an .npz archive"):
        load_model(text)
    with pytest.raises(InputError, match="cannot open"):
        load_model(tmp_path / "missing.npz")
    other = tmp_path / "other.npz"
    np.savez(other, a=np.zeros(3))
    with pytest.raises(InputError, match="no header"):
        load_model(other)


def test_failed_save_keeps_previous_file(saved, small, monkeypatch):
    before = saved.read_bytes()
    model = build_model("lut", small)
    monkeypatch.setattr(model, "to_arrays", lambda: {"delta_m": np.zeros(3), "header": np.zeros(1)})
    with pytest.raises(ValueError, match="header"):
        save_model(model, saved)
    assert saved.read_bytes() == before
    assert zipfile.is_zipfile(saved)
