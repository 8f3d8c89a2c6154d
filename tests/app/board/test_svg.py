"""The SVG print read back: every coordinate equals the TOML's to 0.01 mm."""
import re
import xml.etree.ElementTree as ET

import pytest

from arreg.app.board.printing import print_board
from arreg.tracking.landmarks.layout import DEFAULT_FIXTURE
from tests.app.board.conftest import cells_of_runs, expected_black_cells_mm

NS = {"svg": "http://www.w3.org/2000/svg"}


@pytest.fixture(scope="module")
def svg(tmp_path_factory, board):
    out = tmp_path_factory.mktemp("svg") / "board.svg"
    written = print_board(DEFAULT_FIXTURE, out)
    return written, ET.parse(out).getroot()


def runs_of_path(d: str):
    """(x, y, w, h) of each ``M x0 y0 H x1 V y1 H x0 Z`` rectangle in a path."""
    out = []
    for m in re.finditer(r"M([-\d.]+) ([-\d.]+)H([-\d.]+)V([-\d.]+)H([-\d.]+)Z", d):
        x0, y0, x1, y1, back = map(float, m.groups())
        assert back == x0
        out.append((x0, y0, x1 - x0, y1 - y0))
    assert len(out) == d.count("M")
    return out


def test_page_is_millimetres(svg):
    written, root = svg
    assert root.get("width") == "510mm" and root.get("height") == "415mm"
    assert root.get("viewBox") == "0 0 510 415"
    assert (written.page_w_mm, written.page_h_mm, written.format) == (510, 415, "svg")


def test_tag_cells_are_the_tomls(svg, board):
    _, root = svg
    expected = expected_black_cells_mm(board, 15, 15)
    paths = root.findall("svg:path", NS)
    assert sorted(int(p.get("id").removeprefix("tag-")) for p in paths) == board.tag_ids
    for p in paths:
        tag_id = int(p.get("id").removeprefix("tag-"))
        assert p.get("fill") == "#000000"
        assert cells_of_runs(runs_of_path(p.get("d")), 10.0) == expected[tag_id]


def test_quiet_zones_grid_and_circles_are_the_tomls(svg, board):
    _, root = svg
    rects = root.findall("svg:rect", NS)
    quiet = [r for r in rects if r.get("class") == "quiet-zone"]
    want = {(round(15 + 240 + x * 1000 - 50, 2), round(15 + 180 - y * 1000 - 50, 2))
            for x, y in board.tag_centres_m.values()}
    assert {(round(float(r.get("x")), 2), round(float(r.get("y")), 2)) for r in quiet} == want
    assert all(r.get("width") == r.get("height") == "100" and r.get("fill") == "#ffffff" for r in quiet)
    grid = [r for r in rects if r.get("class") == "grid" and r.get("height") == "360"]
    centres = sorted(round(float(r.get("x")) + float(r.get("width")) / 2, 2) for r in grid[1:-1])
    assert centres == [round(15 + 240 + x * 1000, 2) for x in board.grid_xs()[1:-1]]
    assert all(r.get("width") == "1.2" and r.get("fill") == "#3c3c3c" for r in grid[1:-1])
    circles = root.findall("svg:circle", NS)
    assert len(circles) == 2 * len(board.circles)
    for k, c in enumerate(board.circles):
        for el, r in ((circles[2 * k], c.outer_radius_m), (circles[2 * k + 1], c.inner_radius_m)):
            got = [float(el.get(a)) for a in ("cx", "cy", "r")]
            assert got == pytest.approx([15 + 240 + c.centre_m[0] * 1000, 15 + 180 - c.centre_m[1] * 1000, r * 1000],
                                        abs=0.01)


def test_scale_bar_and_caption(svg):
    written, root = svg
    (bar,) = [r for r in root.findall("svg:rect", NS) if r.get("class") == "scale-bar"]
    assert bar.get("width") == "100"
    texts = {t.get("class"): t.text for t in root.findall("svg:text", NS)}
    assert texts["scale-label"] == "100 mm"
    assert texts["caption"] == (f"board.toml  sha256 {written.fixture_sha256[:12]}  print at 100 % "
                                "(no fit to page); check the scale bar")
