"""toml_line: the line of a loader's error place ("[section] key", "layout[i]", "[circles[k]] key")."""
import pytest

from arreg.calib.errors import InputError
from arreg.calib.input_files import locate_toml_error, toml_line

TEXT = """# a comment with [brackets] and key = 1
[board]
width_m = 0.48   # inline comment
"quoted" = 1

[tags]
size_m = 0.08
layout = [ [0, -0.1, 0.0],  # first row
  # a comment line: [9, 9, 9]
  [1, 0.0, 0.0], [2, 0.1, 0.0],
  [3,
   0.2, 0.0],
]
names = ["a]b", "c,d", 'e[f']

[[circles]]
centre = [0, 0]

[[circles]]
centre = [1, 1]
"""


@pytest.mark.parametrize("place, line", [
    ("[board]", 2), ("[board] width_m", 3), ("[board] quoted", 4), ("[tags] size_m", 7),
    ("[tags] layout", 8), ("[tags] layout[0]", 8), ("[tags] layout[1]", 10), ("[tags] layout[2]", 10),
    ("[tags] layout[3]", 11), ("[tags] names[1]", 14), ("[tags] names[2]", 14),
    ("[circles[0]] centre", 17), ("[circles[1]] centre", 20), ("[circles[1]]", 19),
    ("[board] height_m", 2),  # missing: its table's line
])
def test_places_are_found(place, line):
    assert toml_line(TEXT, place) == line


@pytest.mark.parametrize("place", ["[grid]", "[grid] spacing_m", "[tags] layout[4]", "[circles[2]] centre",
                                   "line 3, column 2", "size"])
def test_places_not_in_the_text(place):
    assert toml_line(TEXT, place) is None


def test_an_error_gets_its_line_in_front():
    e = locate_toml_error(InputError("b.toml", "[tags] size_m", "expected float, got 'x'"), TEXT)
    assert str(e) == "b.toml: line 7: [tags] size_m: expected float, got 'x'"
    same = InputError("b.toml", "[grid] spacing_m", "missing")
    assert locate_toml_error(same, TEXT) is same
