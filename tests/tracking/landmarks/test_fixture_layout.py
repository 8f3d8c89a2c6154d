import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.calib.errors import InputError
from arreg.tracking.landmarks.layout import DEFAULT_FIXTURE, load_fixture


def test_default_fixture_corners_are_in_ippe_order():
    f = load_fixture()
    c = f.tag_corners(4)
    assert_allclose(c[0], [-0.04, -0.035, 0])  # TL: left and up
    assert_allclose(c[2], [0.04, -0.115, 0])   # BR
    assert_allclose(f.tag_object_points()[1], [0.04, 0.04, 0])
    ids, corners = f.all_tag_corners()
    assert ids.tolist() == [0, 1, 2, 3, 4, 5] and corners.shape == (6, 4, 3)


def test_grid_points_avoid_tags_and_circles():
    f = load_fixture()
    pts = f.grid_points()
    assert len(pts) > 50
    assert not np.any(f.covered_by_tag(pts[:, :2]))
    assert_allclose(pts[:, :2] / f.grid_spacing_m, np.round(pts[:, :2] / f.grid_spacing_m), atol=1e-9)


def write(tmp_path, text):
    p = tmp_path / "f.toml"
    p.write_text(text)
    return p


@pytest.mark.parametrize("edit, match", [
    (("size_m = 0.08", "size_m = 0.0801"), "whole texels"),
    (("[1, 0.0, 0.075]", "[0, 0.0, 0.075]"), "duplicate tag id 0"),
    (("[1, 0.0, 0.075]", "[999, 0.0, 0.075]"), "0..586"),
    (('family = "tag36h11"', 'family = "tag25h9"'), "only tag36h11"),
    (("width_m = 0.48", "width_m = \"wide\""), r"\[board\] width_m: expected float"),
    (("outer_rgb = [20, 140, 230]", "outer_rgb = [20, 140]"), "three integers"),
    (("[grid]", "[gird]"), r"\[grid\]: missing section"),
    (("[tags]", "[tags"), "not TOML"),
])
def test_bad_fixture_files_are_one_line_input_errors(tmp_path, edit, match):
    text = DEFAULT_FIXTURE.read_text().replace(*edit, 1)
    with pytest.raises(InputError, match=match) as info:
        load_fixture(write(tmp_path, text))
    assert "\n" not in str(info.value) and str(tmp_path) in str(info.value)


def test_missing_fixture(tmp_path):
    with pytest.raises(InputError, match="no such file"):
        load_fixture(tmp_path / "nope.toml")
