"""A board page as a PNG at ``dpi``, the physical resolution stored (pHYs) so 100 % prints 1:1.

Every rectangle and tag is painted with its exact area coverage per pixel (anti-aliased, no
resampling): a pixel's coverage of a cell grid is ``A_y @ cells @ A_x.T``, where ``A_x[j, k]``
is the overlap of pixel column ``j`` with cell column ``k``; a tag is one grid, so adjacent
cells leave no seam. Discs use the usual one-pixel ramp at the rim, text Pillow's font.
"""
from __future__ import annotations

import io
from typing import Callable

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from arreg.app.board.layout import Cells, Disc, Page, Rect, Text

MM_PER_INCH = 25.4
_ROWS_PER_CHUNK = 512  # bounds the float32 working set of a large shape (board background)


def pixel_size(page: Page, dpi: float) -> tuple[int, int]:
    """(width, height) in pixels of ``page`` at ``dpi``."""
    return int(round(page.width_mm / MM_PER_INCH * dpi)), int(round(page.height_mm / MM_PER_INCH * dpi))


def _overlap(edges_px: np.ndarray, p0: int, p1: int) -> np.ndarray:
    """(p1 - p0, len(edges) - 1) overlap of pixels p0..p1-1 with the intervals between ``edges_px``."""
    p = np.arange(p0, p1, dtype=float)[:, None]
    return np.clip(np.minimum(p + 1, edges_px[None, 1:]) - np.maximum(p, edges_px[None, :-1]), 0.0, 1.0)


def _paint_grid(img: np.ndarray, x_edges: np.ndarray, y_edges: np.ndarray, mask: np.ndarray, rgb) -> None:
    """Blend ``rgb`` into ``img`` with the coverage of the cells ``mask`` on the grid of edges (px)."""
    h, w = img.shape[:2]
    c0, c1 = max(0, int(np.floor(x_edges[0]))), min(w, int(np.ceil(x_edges[-1])))
    r0, r1 = max(0, int(np.floor(y_edges[0]))), min(h, int(np.ceil(y_edges[-1])))
    if c0 >= c1 or r0 >= r1:
        return
    ax = _overlap(x_edges, c0, c1).astype(np.float32)
    colour = np.asarray(rgb, np.float32)
    for r in range(r0, r1, _ROWS_PER_CHUNK):
        re = min(r1, r + _ROWS_PER_CHUNK)
        cover = (_overlap(y_edges, r, re).astype(np.float32) @ mask.astype(np.float32)) @ ax.T
        region = img[r:re, c0:c1].astype(np.float32)
        region += cover[..., None] * (colour - region)
        img[r:re, c0:c1] = np.rint(region).astype(np.uint8)


def _paint_disc(img: np.ndarray, cx: float, cy: float, radius: float, rgb) -> None:
    h, w = img.shape[:2]
    c0, c1 = max(0, int(cx - radius) - 1), min(w, int(cx + radius) + 2)
    r0, r1 = max(0, int(cy - radius) - 1), min(h, int(cy + radius) + 2)
    yy, xx = np.mgrid[r0:r1, c0:c1]
    d = np.hypot(xx + 0.5 - cx, yy + 0.5 - cy)  # from pixel centres
    cover = np.clip(radius - d + 0.5, 0.0, 1.0).astype(np.float32)
    region = img[r0:r1, c0:c1].astype(np.float32)
    region += cover[..., None] * (np.asarray(rgb, np.float32) - region)
    img[r0:r1, c0:c1] = np.rint(region).astype(np.uint8)


def render(page: Page, dpi: float, advance: Callable[[], None] | None = None) -> np.ndarray:
    """The page as RGB uint8 (H, W, 3) at ``dpi``; pixel (r, c) covers page mm ``[c, c+1) * 25.4 / dpi``.

    ``advance`` is called after each shape (a progress bar's step; ``len(page.shapes)`` in all).
    """
    k = dpi / MM_PER_INCH  # px per mm
    w, h = pixel_size(page, dpi)
    img = np.full((h, w, 3), 255, np.uint8)
    texts = []
    for s in page.shapes:
        if advance is not None:
            advance()
        if isinstance(s, Rect):
            _paint_grid(img, np.array([s.x_mm, s.x_mm + s.w_mm]) * k, np.array([s.y_mm, s.y_mm + s.h_mm]) * k,
                        np.ones((1, 1), bool), s.rgb)
        elif isinstance(s, Cells):
            rows, cols = s.black.shape
            _paint_grid(img, (s.x_mm + s.cell_mm * np.arange(cols + 1)) * k,
                        (s.y_mm + s.cell_mm * np.arange(rows + 1)) * k, s.black, s.rgb)
        elif isinstance(s, Disc):
            _paint_disc(img, s.cx_mm * k, s.cy_mm * k, s.r_mm * k, s.rgb)
        elif isinstance(s, Text):
            texts.append(s)
        else:
            raise TypeError(f"no PNG for {type(s).__name__}")
    if texts:  # text is painted last; it sits on the margin, where nothing else is
        pil = Image.fromarray(img)
        draw = ImageDraw.Draw(pil)
        for t in texts:
            font = ImageFont.load_default(size=max(1, int(round(t.size_mm * k))))
            draw.text((t.x_mm * k, t.baseline_mm * k), t.text, fill=(0, 0, 0), font=font, anchor="ls")
        img = np.asarray(pil)
    return img


def png_bytes(page: Page, dpi: float, advance: Callable[[], None] | None = None) -> bytes:
    buffer = io.BytesIO()
    Image.fromarray(render(page, dpi, advance)).save(buffer, format="PNG", dpi=(dpi, dpi), compress_level=3)
    return buffer.getvalue()
