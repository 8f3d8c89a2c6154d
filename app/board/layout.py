"""The printed page of a calibration board: every shape in millimetres, in paint order.

Page frame: origin at the page's top-left corner, x right, y down, millimetres (SVG's frame; the
PDF writer flips y). Shapes are painted in list order, later ones covering earlier ones, in the
order :func:`arreg.app.render.fixture_texture.fixture_texture` paints the simulated board:
board colour, grid lines, each tag's white quiet zone then its black cells, then the circles;
so grid lines are hidden under quiet zones and circles as in the simulator. Sizes are the
fixture's exactly (no texel rounding). Below the board, on the page margin, a strip holds a
100 mm scale bar and one caption line.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from arreg.calib.errors import InputError
from arreg.tracking.landmarks.layout import Fixture
from arreg.tracking.landmarks.tag36h11 import tag36h11_cells

# portrait width x height, mm
PAPERS_MM = {"a4": (210.0, 297.0), "a3": (297.0, 420.0), "letter": (215.9, 279.4), "tabloid": (279.4, 431.8)}
PAGE_MARGIN_MM = 15.0   # around the board when the page is made to measure (no paper)
PAPER_MARGIN_MM = 5.0   # least clearance on a paper size: office printers leave ~4-5 mm unprinted
STRIP_MM = 25.0         # below the board: scale bar, its label and the caption
SCALE_BAR_MM = 100.0
TICK_EVERY_MM = 10.0
LABEL = "100 mm"
LABEL_SIZE_MM = 3.5
CAPTION_SIZE_MM = 3.0
# Upper bound of Helvetica's mean advance per character (em); sizes the caption, never a shape.
_EM_PER_CHAR = 0.6
WHITE, BLACK = (255, 255, 255), (0, 0, 0)


@dataclass(frozen=True)
class Rect:
    """Filled axis-aligned rectangle: top-left ``(x_mm, y_mm)``, size ``w_mm`` x ``h_mm``."""

    x_mm: float
    y_mm: float
    w_mm: float
    h_mm: float
    rgb: tuple[int, int, int]
    role: str


@dataclass(frozen=True)
class Cells:
    """A tag's black cells: ``black[r, c]`` fills the square of side ``cell_mm`` at
    ``(x_mm + c * cell_mm, y_mm + r * cell_mm)``; one shape, so writers fill it as one union."""

    x_mm: float
    y_mm: float
    cell_mm: float
    black: np.ndarray
    rgb: tuple[int, int, int]
    role: str
    tag_id: int

    def runs(self) -> list[tuple[float, float, float, float]]:
        """The black cells as ``(x, y, w, h)`` rectangles, one per horizontal run of a row."""
        out = []
        for r, row in enumerate(self.black):
            padded = np.concatenate([[False], row, [False]]).astype(int)
            starts, ends = np.flatnonzero(np.diff(padded) == 1), np.flatnonzero(np.diff(padded) == -1)
            out += [(self.x_mm + s * self.cell_mm, self.y_mm + r * self.cell_mm, (e - s) * self.cell_mm, self.cell_mm)
                    for s, e in zip(starts, ends)]
        return out


@dataclass(frozen=True)
class Disc:
    """Filled circle: centre ``(cx_mm, cy_mm)``, radius ``r_mm``."""

    cx_mm: float
    cy_mm: float
    r_mm: float
    rgb: tuple[int, int, int]
    role: str


@dataclass(frozen=True)
class Text:
    """One line of black text starting at ``x_mm`` on the baseline ``baseline_mm``; ``size_mm`` is the em."""

    x_mm: float
    baseline_mm: float
    size_mm: float
    text: str
    role: str


@dataclass(frozen=True)
class Page:
    """A page: its size, where the board sits, and every shape in paint order."""

    width_mm: float
    height_mm: float
    paper: str | None
    landscape: bool  # the paper turned (with ``paper``), or a page wider than tall (without)
    board_x_mm: float  # the board's top-left corner on the page
    board_y_mm: float
    board_w_mm: float
    board_h_mm: float
    shapes: tuple

    def board_to_page_mm(self, xy_m: np.ndarray) -> np.ndarray:
        """Page mm (N, 2) of board-frame points (N, 2) in metres (board x right, y up)."""
        xy = np.asarray(xy_m, float).reshape(-1, 2) * 1000.0
        return np.column_stack([self.board_x_mm + self.board_w_mm / 2 + xy[:, 0],
                                self.board_y_mm + self.board_h_mm / 2 - xy[:, 1]])

    @property
    def orientation(self) -> str:
        return "landscape" if self.landscape else "portrait"


def format_mm(v: float) -> str:
    """A page length for the vector writers: 4 decimals (0.1 µm), trailing zeros dropped."""
    s = f"{v:.4f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def text_width_mm(text: str, size_mm: float) -> float:
    """Generous width of a text line (Helvetica's mean advance is below ``_EM_PER_CHAR`` em)."""
    return _EM_PER_CHAR * size_mm * len(text)


def _scale_bar_width_mm() -> float:
    return SCALE_BAR_MM + LABEL_SIZE_MM + text_width_mm(LABEL, LABEL_SIZE_MM)


def _board_shapes(fixture: Fixture, page: Page) -> list:
    bx, by, bw, bh = page.board_x_mm, page.board_y_mm, page.board_w_mm, page.board_h_mm
    shapes: list = [Rect(bx, by, bw, bh, fixture.board_rgb, "board")]
    half_line = fixture.grid_line_width_m * 1000.0 / 2
    for x in page.board_to_page_mm(np.column_stack([fixture.grid_xs(), np.zeros(len(fixture.grid_xs()))]))[:, 0]:
        x = float(x)
        x0, x1 = max(bx, x - half_line), min(bx + bw, x + half_line)  # edge lines are cut by the board's edge
        shapes.append(Rect(x0, by, x1 - x0, bh, fixture.grid_rgb, "grid"))
    for y in page.board_to_page_mm(np.column_stack([np.zeros(len(fixture.grid_ys())), fixture.grid_ys()]))[:, 1]:
        y = float(y)
        y0, y1 = max(by, y - half_line), min(by + bh, y + half_line)
        shapes.append(Rect(bx, y0, bw, y1 - y0, fixture.grid_rgb, "grid"))
    size, quiet = fixture.tag_size_m * 1000.0, fixture.quiet_zone_m * 1000.0
    for tag_id in fixture.tag_ids:
        cx, cy = map(float, page.board_to_page_mm(fixture.tag_centres_m[tag_id])[0])
        shapes.append(Rect(cx - size / 2 - quiet, cy - size / 2 - quiet, size + 2 * quiet, size + 2 * quiet,
                           WHITE, "quiet-zone"))
        shapes.append(Cells(cx - size / 2, cy - size / 2, size / 8, tag36h11_cells(tag_id), BLACK, "tag",
                            int(tag_id)))
    for circle in fixture.circles:
        cx, cy = map(float, page.board_to_page_mm(circle.centre_m)[0])
        shapes.append(Disc(cx, cy, circle.outer_radius_m * 1000.0, circle.outer_rgb, "circle-outer"))
        shapes.append(Disc(cx, cy, circle.inner_radius_m * 1000.0, circle.inner_rgb, "circle-inner"))
    return shapes


def _strip_shapes(page: Page, left_mm: float, caption: str, caption_size_mm: float) -> list:
    """Scale bar (ticks every 10 mm, longer at 0, 50, 100) and caption, below the board."""
    top = page.board_y_mm + page.board_h_mm
    bar_top, bar_h, tick_w = top + 9.0, 1.0, 0.3
    shapes: list = [Rect(left_mm, bar_top, SCALE_BAR_MM, bar_h, BLACK, "scale-bar")]
    for k in range(int(SCALE_BAR_MM / TICK_EVERY_MM) + 1):
        tick_top = top + (4.5 if k % 5 == 0 else 6.0)
        shapes.append(Rect(left_mm + k * TICK_EVERY_MM - tick_w / 2, tick_top, tick_w, bar_top + bar_h - tick_top,
                           BLACK, "scale-tick"))
    shapes.append(Text(left_mm + SCALE_BAR_MM + LABEL_SIZE_MM, bar_top + bar_h, LABEL_SIZE_MM, LABEL, "scale-label"))
    shapes.append(Text(left_mm, top + 17.0, caption_size_mm, caption, "caption"))
    return shapes


def _fmt(v: float) -> str:
    return f"{v:.1f}".rstrip("0").rstrip(".")


def _paper_page(board_w: float, board_h: float, paper: str, margin_mm: float) -> tuple[float, float, bool]:
    """(page width, page height, landscape) of ``paper`` holding the board and strip, portrait first."""
    if paper not in PAPERS_MM:
        raise InputError(None, "--paper", f"unknown paper {paper!r}; choose one of {', '.join(PAPERS_MM)}")
    pw, ph = PAPERS_MM[paper]
    content_w, content_h = max(board_w, _scale_bar_width_mm()), board_h + STRIP_MM
    for w, h, landscape in ((pw, ph, False), (ph, pw, True)):
        if content_w + 2 * margin_mm <= w + 1e-9 and content_h + 2 * margin_mm <= h + 1e-9:
            return w, h, landscape
    raise InputError(None, "--paper", f"board {_fmt(board_w)} x {_fmt(board_h)} mm (+ {_fmt(STRIP_MM)} mm for the "
                                      f"scale bar, {_fmt(margin_mm)} mm margins) does not fit {paper} "
                                      f"{_fmt(pw)} x {_fmt(ph)} mm (either way)")


def board_page(fixture: Fixture, caption: str, paper: str | None = None, margin_mm: float | None = None) -> Page:
    """The page printing ``fixture`` at 1:1.

    Without ``paper`` the page is made to measure: the board (or the strip, when wider) plus
    ``margin_mm`` (default 15) on every side, the strip below the board. With ``paper`` the
    board and strip are centred on that paper, portrait or else landscape, keeping at least
    ``margin_mm`` (default 5) clear; a board that fits neither way is an :class:`InputError`
    naming both sizes. The caption shrinks to the paper's width if it must.
    """
    board_w, board_h = fixture.width_m * 1000.0, fixture.height_m * 1000.0
    margin = (PAGE_MARGIN_MM if paper is None else PAPER_MARGIN_MM) if margin_mm is None else float(margin_mm)
    if not math.isfinite(margin) or margin < 0:
        raise InputError(None, "--margin", f"must be a finite length >= 0 mm, got {margin_mm!r}")
    if paper is None:
        content_w = max(board_w, _scale_bar_width_mm(), text_width_mm(caption, CAPTION_SIZE_MM))
        width, height = content_w + 2 * margin, board_h + STRIP_MM + 2 * margin
        landscape = width > height
        board_y = margin
    else:
        width, height, landscape = _paper_page(board_w, board_h, paper, margin)
        content_w = max(board_w, _scale_bar_width_mm())
        board_y = (height - board_h - STRIP_MM) / 2
    board_x = (width - board_w) / 2
    left = min(board_x, (width - content_w) / 2)
    room = width - margin - left
    caption_size = min(CAPTION_SIZE_MM, room / max(1e-9, text_width_mm(caption, 1.0)))
    page = Page(width, height, paper, landscape, board_x, board_y, board_w, board_h, ())
    shapes = _board_shapes(fixture, page) + _strip_shapes(page, left, caption, caption_size)
    return Page(width, height, paper, landscape, board_x, board_y, board_w, board_h, tuple(shapes))
