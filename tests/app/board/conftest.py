"""Boards for the print tests: the packaged one, a small one that fits A4, a wide one that needs landscape."""
import numpy as np
import pytest

from arreg.tracking.landmarks.layout import DEFAULT_FIXTURE, load_fixture
from arreg.tracking.landmarks.tag36h11 import tag36h11_cells

SMALL_BOARD = """
[board]
width_m = {w}
height_m = {h}
texels_per_m = 4000
rgb = [240, 240, 240]

[grid]
spacing_m = 0.015
line_width_m = 0.001
rgb = [50, 50, 50]

[tags]
family = "tag36h11"
size_m = 0.04
quiet_zone_m = 0.005
layout = [[7, -0.035, 0.0], [11, 0.035, 0.0]]

[[circles]]
centre = [0.06, 0.045]
outer_radius_m = 0.008
inner_radius_m = 0.004
outer_rgb = [230, 40, 60]
inner_rgb = [40, 200, 80]
"""


def write_board(folder, name="small.toml", w=0.15, h=0.12):
    path = folder / name
    path.write_text(SMALL_BOARD.format(w=w, h=h))
    return path


@pytest.fixture
def small_toml(tmp_path):
    return write_board(tmp_path)


@pytest.fixture(scope="module")
def board():
    return load_fixture(DEFAULT_FIXTURE)


def expected_black_cells_mm(fixture, board_left_mm, board_top_mm):
    """{tag id: set of (x, y) page-mm top-left corners of its black cells, rounded to 0.01 mm},
    straight from the TOML numbers: centre (m, y up) -> page (mm, y down) around the board's top-left."""
    out = {}
    size, cell = fixture.tag_size_m * 1000, fixture.tag_size_m * 1000 / 8
    for tag_id, (cx, cy) in fixture.tag_centres_m.items():
        left = board_left_mm + fixture.width_m * 1000 / 2 + cx * 1000 - size / 2
        top = board_top_mm + fixture.height_m * 1000 / 2 - cy * 1000 - size / 2
        rows, cols = np.nonzero(tag36h11_cells(tag_id))
        out[tag_id] = {(round(left + c * cell, 2), round(top + r * cell, 2)) for r, c in zip(rows, cols)}
    return out


def cells_of_runs(runs, cell_mm):
    """Split (x, y, w, h) runs of whole cells into the set of their cells' top-left corners (0.01 mm)."""
    out = set()
    for x, y, w, h in runs:
        n = w / cell_mm
        assert abs(h - cell_mm) < 1e-6 and abs(n - round(n)) < 1e-6, (x, y, w, h)
        out |= {(round(x + k * cell_mm, 2), round(y, 2)) for k in range(int(round(n)))}
    return out
