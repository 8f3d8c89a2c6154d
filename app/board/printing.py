"""``arreg board print``'s work: fixture TOML in, a 1:1 PDF, SVG or PNG page out (atomically).

The output path and format are checked before anything is read or drawn; the page comes from
:func:`arreg.app.board.layout.board_page`, the bytes from the writer the extension names.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

from arreg.app.board.layout import board_page
from arreg.calib.atomic_write import atomic_write
from arreg.calib.errors import InputError
from arreg.calib.provenance import file_sha256
from arreg.tracking.landmarks.layout import load_fixture

FORMATS = {".pdf": "pdf", ".svg": "svg", ".png": "png"}
DEFAULT_DPI = 300
DPI_RANGE = (50, 1200)
MAX_PIXELS = 120_000_000  # ~1.5 GB while painting; the packaged board at 600 dpi is 118 Mpx
CAPTION = "{name}  sha256 {sha}  print at 100 % (no fit to page); check the scale bar"


@dataclass(frozen=True)
class BoardPrint:
    """What was written: the file, its format and page, and the fixture it prints."""

    output: str
    format: str
    page_w_mm: float
    page_h_mm: float
    paper: str | None
    orientation: str
    board_w_mm: float
    board_h_mm: float
    board_x_mm: float  # board's top-left corner on the page
    board_y_mm: float
    fixture: str
    fixture_sha256: str
    tag_ids: list[int]
    dpi: int | None
    pixels: tuple[int, int] | None

    def line(self) -> str:
        page = f"{_n(self.page_w_mm)} x {_n(self.page_h_mm)} mm"
        page = f"{self.paper} {self.orientation} ({page})" if self.paper else f"a {page} page"
        raster = f", {self.dpi} dpi, {self.pixels[0]} x {self.pixels[1]} px" if self.dpi else ""
        return (f"{self.output}: board {_n(self.board_w_mm)} x {_n(self.board_h_mm)} mm "
                f"({len(self.tag_ids)} tags) on {page}, {self.format}{raster}; "
                "print at 100 %, then check the 100 mm scale bar")

    def to_json(self) -> dict:
        d = dict(self.__dict__)
        d["pixels"] = list(self.pixels) if self.pixels else None
        return d


def _n(v: float) -> str:
    return f"{v:.1f}".rstrip("0").rstrip(".")


def output_format(output: str | os.PathLike) -> str:
    """The format the extension names; a bad extension or an unwritable place is an InputError."""
    path = Path(output)
    if path.is_dir():
        raise InputError(path, None, "is a directory; give a file name")
    fmt = FORMATS.get(path.suffix.lower())
    if fmt is None:
        raise InputError(path, None, f"unknown output format {path.suffix or '(no extension)'!r}; "
                                     f"use {', '.join(FORMATS)}")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(path, None, f"folder {str(parent)!r} does not exist")
    if not os.access(parent, os.W_OK):
        raise InputError(path, None, f"folder {str(parent)!r} is not writable")
    return fmt


def check_dpi(dpi) -> int:
    if isinstance(dpi, bool) or not isinstance(dpi, int) or not DPI_RANGE[0] <= dpi <= DPI_RANGE[1]:
        raise InputError(None, "--dpi", f"expected a whole number {DPI_RANGE[0]}..{DPI_RANGE[1]}, got {dpi!r}")
    return dpi


def print_board(fixture_path: str | os.PathLike, output: str | os.PathLike, paper: str | None = None,
                dpi: int = DEFAULT_DPI, margin_mm: float | None = None, show_progress: bool = False) -> BoardPrint:
    """Write the fixture's board at 1:1 to ``output`` (.pdf, .svg or .png) and say what was written.

    ``show_progress``: a progress bar on stderr while a PNG is painted (the vector formats are instant).
    """
    fmt = output_format(output)
    dpi = check_dpi(dpi)
    if margin_mm is not None and not (math.isfinite(margin_mm) and margin_mm >= 0):
        raise InputError(None, "--margin", f"must be a finite length >= 0 mm, got {margin_mm!r}")
    fixture = load_fixture(fixture_path)
    name, sha = Path(fixture_path).name, file_sha256(fixture_path)
    page = board_page(fixture, CAPTION.format(name=name, sha=sha[:12]), paper, margin_mm)
    title = f"{name} (sha256 {sha[:12]}) at 1:1"
    pixels = None
    if fmt == "pdf":
        from arreg.app.board.pdf import pdf_bytes
        data = pdf_bytes(page, title)
    elif fmt == "svg":
        from arreg.app.board.svg import svg_bytes
        data = svg_bytes(page, title)
    else:
        from arreg.app.board.png import pixel_size, png_bytes
        pixels = pixel_size(page, dpi)
        if pixels[0] * pixels[1] > MAX_PIXELS:
            raise InputError(None, "--dpi", f"{dpi} dpi makes a {pixels[0]} x {pixels[1]} px page "
                                            f"(> {MAX_PIXELS // 1_000_000} Mpx); use a lower --dpi")
        if show_progress:
            from arreg.app.progress import progress

            with progress() as bar:
                task = bar.add_task(f"painting {pixels[0]} x {pixels[1]} px", total=len(page.shapes), status="",
                                    unit="shapes")
                data = png_bytes(page, dpi, lambda: bar.advance(task))
        else:
            data = png_bytes(page, dpi)
    with atomic_write(output, "wb") as handle:
        handle.write(data)
    return BoardPrint(os.fspath(output), fmt, page.width_mm, page.height_mm, paper, page.orientation,
                      page.board_w_mm, page.board_h_mm, page.board_x_mm, page.board_y_mm, os.fspath(fixture_path),
                      sha, [int(i) for i in fixture.tag_ids], dpi if fmt == "png" else None, pixels)
