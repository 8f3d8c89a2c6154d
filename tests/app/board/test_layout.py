"""The board page in millimetres: sizes, placement, paint order, scale bar, paper fitting."""
import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.app.board.layout import PAPERS_MM, STRIP_MM, Cells, Disc, Rect, Text, board_page
from arreg.calib.errors import InputError
from arreg.tracking.landmarks.layout import load_fixture
from tests.app.board.conftest import cells_of_runs, expected_black_cells_mm, write_board

CAPTION = "board.toml  sha256 0123456789ab  print at 100 % (no fit to page); check the scale bar"


def of(page, cls, role=None):
    return [s for s in page.shapes if isinstance(s, cls) and (role is None or s.role == role)]


def test_page_to_measure_is_board_plus_margins_plus_strip(board):
    page = board_page(board, CAPTION)
    assert (page.width_mm, page.height_mm) == (480 + 2 * 15, 15 + 360 + STRIP_MM + 15)
    assert (page.board_x_mm, page.board_y_mm, page.board_w_mm, page.board_h_mm) == (15, 15, 480, 360)
    assert page.paper is None
    page = board_page(board, CAPTION, margin_mm=8)
    assert (page.width_mm, page.height_mm, page.board_x_mm) == (496, 8 + 360 + STRIP_MM + 8, 8)


def test_tags_quiet_zones_and_circles_are_where_the_toml_puts_them(board):
    page = board_page(board, CAPTION)
    tags = {s.tag_id: s for s in of(page, Cells)}
    assert sorted(tags) == board.tag_ids
    expected = expected_black_cells_mm(board, 15, 15)
    for tag_id, shape in tags.items():
        assert shape.cell_mm == pytest.approx(10.0)
        assert cells_of_runs(shape.runs(), shape.cell_mm) == expected[tag_id]
    quiet = of(page, Rect, "quiet-zone")
    assert len(quiet) == len(tags)
    for q, tag_id in zip(quiet, sorted(tags)):
        cx, cy = board.tag_centres_m[tag_id] * 1000
        assert_allclose([q.x_mm, q.y_mm, q.w_mm, q.h_mm], [15 + 240 + cx - 50, 15 + 180 - cy - 50, 100, 100],
                        atol=1e-9)
    discs = of(page, Disc)
    for k, circle in enumerate(board.circles):
        outer, inner = discs[2 * k], discs[2 * k + 1]
        centre = [15 + 240 + circle.centre_m[0] * 1000, 15 + 180 - circle.centre_m[1] * 1000]
        assert_allclose([outer.cx_mm, outer.cy_mm, outer.r_mm], [*centre, circle.outer_radius_m * 1000], atol=1e-9)
        assert_allclose([inner.cx_mm, inner.cy_mm, inner.r_mm], [*centre, circle.inner_radius_m * 1000], atol=1e-9)
        assert (outer.rgb, inner.rgb) == (circle.outer_rgb, circle.inner_rgb)


def test_corner_order_on_the_page_is_the_fixtures(board):
    page = board_page(board, CAPTION)
    for tag_id in board.tag_ids:
        tl, tr, br, bl = page.board_to_page_mm(board.tag_corners(tag_id)[:, :2])
        shape = next(s for s in of(page, Cells) if s.tag_id == tag_id)
        assert_allclose(tl, [shape.x_mm, shape.y_mm], atol=1e-9)  # top-left as printed: smallest x and y
        assert_allclose(br, tl + 80, atol=1e-9)
        assert_allclose([tr[0], tr[1], bl[0], bl[1]], [tl[0] + 80, tl[1], tl[0], tl[1] + 80], atol=1e-9)


def test_grid_lines_span_the_board_and_are_painted_under_tags_and_circles(board):
    page = board_page(board, CAPTION)
    grid = of(page, Rect, "grid")
    assert len(grid) == len(board.grid_xs()) + len(board.grid_ys())
    vertical = [g for g in grid if g.h_mm == 360]
    centres = sorted(g.x_mm + g.w_mm / 2 for g in vertical[1:-1])
    assert_allclose(centres, 15 + 240 + board.grid_xs()[1:-1] * 1000, atol=1e-9)
    assert all(g.w_mm == pytest.approx(1.2) for g in vertical[1:-1])
    assert vertical[0].x_mm == 15 and vertical[0].w_mm == pytest.approx(0.6)  # the edge line, cut by the edge
    kinds = [s.role for s in page.shapes]
    assert kinds[0] == "board"
    assert max(i for i, k in enumerate(kinds) if k == "grid") < min(i for i, k in enumerate(kinds) if k == "quiet-zone")
    assert max(i for i, k in enumerate(kinds) if k == "tag") < min(i for i, k in enumerate(kinds) if k == "circle-outer")


def test_scale_bar_and_caption_sit_below_the_board(board):
    page = board_page(board, CAPTION)
    bottom = page.board_y_mm + page.board_h_mm
    (bar,) = of(page, Rect, "scale-bar")
    assert bar.w_mm == 100 and bar.y_mm > bottom
    ticks = of(page, Rect, "scale-tick")
    assert_allclose([t.x_mm + t.w_mm / 2 - bar.x_mm for t in ticks], np.arange(0, 101, 10), atol=1e-9)
    assert all(t.y_mm > bottom and t.y_mm + t.h_mm == bar.y_mm + bar.h_mm for t in ticks)
    label, caption = of(page, Text)
    assert label.text == "100 mm" and label.x_mm > bar.x_mm + 100
    assert caption.text == CAPTION and bottom < caption.baseline_mm < bottom + STRIP_MM


def test_packaged_board_does_not_fit_a4_and_says_both_sizes(board):
    with pytest.raises(InputError) as info:
        board_page(board, CAPTION, paper="a4")
    msg = str(info.value)
    assert "board 480 x 360 mm" in msg and "a4 210 x 297 mm" in msg and "either way" in msg and "\n" not in msg


def test_small_board_is_centred_on_a4_portrait(tmp_path):
    fixture = load_fixture(write_board(tmp_path))
    page = board_page(fixture, CAPTION, paper="a4")
    assert (page.width_mm, page.height_mm, page.landscape) == (210, 297, False)
    assert page.board_x_mm == pytest.approx((210 - 150) / 2)
    top_gap = page.board_y_mm
    bottom_gap = 297 - (page.board_y_mm + 120 + STRIP_MM)
    assert top_gap == pytest.approx(bottom_gap)
    for s in of(page, Rect) + of(page, Cells):
        assert 5 <= s.x_mm and s.x_mm + getattr(s, "w_mm", 0) <= 205


def test_wide_board_turns_the_paper(tmp_path):
    fixture = load_fixture(write_board(tmp_path, w=0.25, h=0.15))
    page = board_page(fixture, CAPTION, paper="a4")
    assert (page.width_mm, page.height_mm, page.landscape, page.orientation) == (297, 210, True, "landscape")


@pytest.mark.parametrize("paper", sorted(PAPERS_MM))
def test_every_paper_is_portrait_first(tmp_path, paper):
    page = board_page(load_fixture(write_board(tmp_path)), CAPTION, paper=paper)
    assert (page.width_mm, page.height_mm) == PAPERS_MM[paper]


@pytest.mark.parametrize("margin", [-1.0, float("nan")])
def test_bad_margin_is_refused(board, margin):
    with pytest.raises(InputError, match="--margin"):
        board_page(board, CAPTION, margin_mm=margin)
