"""load_fixture refuses boards that cannot be printed or measured: one line naming the line, key and tags."""
import re

import pytest

from arreg.calib.errors import InputError
from arreg.tracking.landmarks.fixture_checks import MIN_GRID_CROSSINGS
from arreg.tracking.landmarks.layout import DEFAULT_FIXTURE, load_fixture

BOARD = DEFAULT_FIXTURE.read_text()


def _refusal(tmp_path, old: str, new: str) -> tuple[str, str]:
    """The one-line error for the packaged board with ``old`` replaced by ``new``, and the new text."""
    assert BOARD.count(old) == 1, old
    text = BOARD.replace(old, new)
    path = tmp_path / "board-edit.toml"
    path.write_text(text)
    with pytest.raises(InputError) as info:
        load_fixture(path)
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith(f"{path}: line ")
    return msg, text


def _line_of(text: str, fragment: str, after: str | None = None) -> int:
    """1-based line of the first line holding ``fragment`` (after the line holding ``after``)."""
    lines = text.splitlines()
    start = 0 if after is None else next(i for i, line in enumerate(lines) if after in line) + 1
    return next(i for i in range(start, len(lines)) if fragment in lines[i]) + 1


def _circle_line(text: str, k: int) -> int:
    """Line of ``centre =`` in the k-th [[circles]] table."""
    headers = [i for i, line in enumerate(text.splitlines()) if line.strip() == "[[circles]]"]
    return next(i for i in range(headers[k], len(text.splitlines())) if "centre =" in text.splitlines()[i]) + 1


def test_the_packaged_board_passes_and_holds_out_its_centre_column():
    f = load_fixture()
    assert f.holdout_tags == (1, 4) and len(f.grid_crossings()) >= MIN_GRID_CROSSINGS
    assert f.record()["file"] == "board.toml" and len(f.record()["sha256"]) == 64


def test_tags_whose_quiet_zones_overlap(tmp_path):
    msg, text = _refusal(tmp_path, "[1, 0.0, 0.075]", "[1, 0.06, 0.075]")
    assert f"line {_line_of(text, '[2, 0.15, 0.075]')}: [tags] layout[2]: tags 1 and 2 overlap" in msg


def test_a_tag_over_a_circle(tmp_path):
    msg, text = _refusal(tmp_path, "centre = [-0.21, 0.15]", "centre = [-0.15, 0.02]")
    assert f"line {_circle_line(text, 0)}: [circles[0]] centre: circle 0 overlaps tag 0" in msg


def test_circles_over_each_other(tmp_path):
    msg, text = _refusal(tmp_path, "centre = [0.21, 0.15]", "centre = [-0.19, 0.15]")
    assert f"line {_circle_line(text, 1)}: [circles[1]] centre: circles 0 and 1 overlap" in msg


def test_a_tag_with_its_quiet_zone_off_the_board(tmp_path):
    msg, text = _refusal(tmp_path, "[2, 0.15, 0.075]", "[2, 0.2, 0.075]")
    assert f"line {_line_of(text, '[2, 0.2, 0.075]')}: [tags] layout[2]: tag 2 with its quiet zone leaves" in msg


def test_a_circle_off_the_board(tmp_path):
    msg, text = _refusal(tmp_path, "centre = [0.21, 0.15]", "centre = [0.23, 0.15]")
    assert f"line {_circle_line(text, 1)}: [circles[1]] centre: circle 1 leaves the 0.48 x 0.36 m board" in msg


def test_a_repeated_tag_id(tmp_path):
    msg, text = _refusal(tmp_path, "[4, 0.0, -0.075]", "[2, 0.0, -0.075]")
    assert f"line {_line_of(text, '[2, 0.0, -0.075]')}: [tags] layout[4]: duplicate tag id 2 (also layout[2])" in msg


def test_too_few_grid_crossings_to_measure(tmp_path):
    msg, text = _refusal(tmp_path, "spacing_m = 0.03", "spacing_m = 0.12")
    m = re.search(r"only (\d+) full grid crossings", msg)
    assert m and int(m[1]) < MIN_GRID_CROSSINGS
    assert msg.split(": ", 2)[1:2] == [f"line {_line_of(text, 'spacing_m = 0.12')}"] and "[grid] spacing_m" in msg


def test_a_held_out_tag_that_is_not_on_the_board(tmp_path):
    msg, text = _refusal(tmp_path, "holdout = [1, 4]", "holdout = [1, 9]")
    assert f"line {_line_of(text, 'holdout = [1, 9]')}: [tags] holdout: held-out tag 9 is not on the board" in msg


def test_holding_out_every_tag(tmp_path):
    msg, _ = _refusal(tmp_path, "holdout = [1, 4]", "holdout = [0, 1, 2, 3, 4, 5]")
    assert "[tags] holdout: holds out every tag" in msg and "none is left to correct with" in msg


def test_tags_off_whole_texels_name_the_tag(tmp_path):
    msg, text = _refusal(tmp_path, "[3, -0.15, -0.075]", "[3, -0.15013, -0.075]")
    assert f"line {_line_of(text, '[3, -0.15013')}: [tags] layout[3]: tag 3: edges/cells not on whole texels" in msg


@pytest.mark.parametrize("old, new, key", [
    ("quiet_zone_m = 0.01", "quiet_zone_m = -0.01", "[tags] quiet_zone_m: must be >= 0"),
    ("spacing_m = 0.03", "spacing_m = 0", "[grid] spacing_m: must be positive"),
    ("[0.21, 0.15]\nouter_radius_m = 0.014\ninner_radius_m = 0.006", "[0.21, 0.15]\nouter_radius_m = 0.014\ninner_radius_m = 0.02",
     "[circles[1]] inner_radius_m: circle 1: need 0 < inner_radius_m < outer_radius_m"),
])
def test_sizes_must_make_sense(tmp_path, old, new, key):
    msg, text = _refusal(tmp_path, old, new)
    changed = next(line for line in new.splitlines() if line not in old.splitlines())
    assert f"line {_line_of(text, changed)}: {key}" in msg


def test_a_wrong_type_is_located_by_line_and_key(tmp_path):
    msg, text = _refusal(tmp_path, "size_m = 0.08", "size_m = 'x'")
    assert msg.endswith(f"board-edit.toml: line {_line_of(text, 'size_m = ')}: [tags] size_m: expected float, got 'x'")


def test_a_missing_key_is_located_at_its_table(tmp_path):
    msg, text = _refusal(tmp_path, "size_m = 0.08\n", "")
    assert f"line {_line_of(text, '[tags]')}: [tags] size_m: missing" in msg


def test_a_bad_layout_row_is_located_at_the_row(tmp_path):
    msg, text = _refusal(tmp_path, "[5, 0.15, -0.075]", "[5, 0.15]")
    assert f"line {_line_of(text, '[5, 0.15]')}: [tags] layout[5]: expected [id, x, y]" in msg


def test_without_holdout_the_tag_nearest_the_centre_is_held_out(tmp_path):
    path = tmp_path / "b.toml"
    path.write_text(BOARD.replace("holdout = [1, 4]\n", "").replace("[4, 0.0, -0.075]", "[4, 0.0, -0.07]"))
    assert load_fixture(path).holdout_tags == (4,)
    path.write_text(BOARD.replace("holdout = [1, 4]\n", ""))
    assert load_fixture(path).holdout_tags == (1,)  # 1 and 4 tie: the lower id
