"""The PDF print: its content stream read back equals the TOML to 0.01 mm, and poppler's
rasterisation at 600 dpi gives every tag to the AprilTag detector at its size, place and corner order."""
import re
import shutil
import subprocess

import cv2
import numpy as np
import pytest

from arreg.app.board.printing import print_board
from arreg.tracking.landmarks.apriltags import TagDetector
from arreg.tracking.landmarks.layout import DEFAULT_FIXTURE
from tests.app.board.conftest import cells_of_runs, expected_black_cells_mm

PT_PER_MM = 72 / 25.4
DPI = 600


@pytest.fixture(scope="module")
def pdf(tmp_path_factory):
    out = tmp_path_factory.mktemp("pdf") / "board.pdf"
    return print_board(DEFAULT_FIXTURE, out), out


def content(path) -> str:
    data = path.read_bytes()
    start = data.index(b"stream\n") + len(b"stream\n")
    return data[start:data.index(b"endstream", start)].decode("latin-1")


def filled_rects(stream: str):
    """[(rgb 0..1, [(x, y, w, h), ...])] per fill (``f``), in the stream's (mm) coordinates."""
    out, colour, rects = [], None, []
    for line in stream.splitlines():
        if line.startswith("%"):
            continue
        tokens = line.split()
        i = 0
        while i < len(tokens):
            if tokens[i] == "rg":
                colour = tuple(float(t) for t in tokens[i - 3:i])
            elif tokens[i] == "re":
                rects.append(tuple(float(t) for t in tokens[i - 4:i]))
            elif tokens[i] == "f":
                if rects:
                    out.append((colour, rects))
                rects = []
            i += 1
    return out


def test_page_size_and_frame(pdf):
    written, path = pdf
    data = path.read_bytes()
    box = [float(v) for v in re.search(rb"/MediaBox \[([^\]]+)\]", data).group(1).split()]
    assert box == pytest.approx([0, 0, 510 * PT_PER_MM, 415 * PT_PER_MM], abs=1e-3)
    first = content(path).splitlines()[0].split()
    assert first[-1] == "cm" and [float(v) for v in first[:6]] == pytest.approx(
        [PT_PER_MM, 0, 0, -PT_PER_MM, 0, 415 * PT_PER_MM], abs=1e-8)
    assert b"/PrintScaling /None" in data and written.format == "pdf"


def test_tag_cells_in_the_content_stream_are_the_tomls(pdf, board):
    _, path = pdf
    expected = expected_black_cells_mm(board, 15, 15)
    black = [rects for colour, rects in filled_rects(content(path)) if colour == (0, 0, 0) and len(rects) > 1]
    assert len(black) == len(board.tag_ids)  # one fill per tag
    got = [cells_of_runs(rects, 10.0) for rects in black]
    assert got == [expected[i] for i in board.tag_ids]


def test_grid_and_quiet_zones_in_the_content_stream(pdf, board):
    _, path = pdf
    fills = filled_rects(content(path))
    white = [r for c, (r,) in ((c, rs) for c, rs in fills if len(rs) == 1) if c == (1, 1, 1)]
    want = {(round(15 + 240 + x * 1000 - 50, 2), round(15 + 180 - y * 1000 - 50, 2), 100.0, 100.0)
            for x, y in board.tag_centres_m.values()}
    assert {tuple(round(v, 2) for v in r) for r in white} == want
    grey = round(60 / 255, 4)
    vertical = sorted(r for c, (r,) in ((c, rs) for c, rs in fills if len(rs) == 1)
                      if c == (grey,) * 3 and r[3] == 360)
    assert [round(x + w / 2, 2) for x, _, w, _ in vertical[1:-1]] == [round(15 + 240 + x * 1000, 2)
                                                                       for x in board.grid_xs()[1:-1]]


def read_gray(path) -> np.ndarray:
    img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    assert img is not None, path
    return img


@pytest.mark.timeout(120)
def test_poppler_600_dpi_gives_every_tag_at_its_size_place_and_corner_order(pdf, board, tmp_path):
    if shutil.which("pdftoppm") is None:
        pytest.skip("poppler's pdftoppm is not installed (make install installs poppler-utils)")
    written, path = pdf
    subprocess.run(["pdftoppm", "-r", str(DPI), "-gray", "-singlefile", str(path), str(tmp_path / "page")],
                   check=True, timeout=100)
    gray = read_gray(tmp_path / "page.pgm")
    assert gray.shape == (np.ceil(415 / 25.4 * DPI), np.ceil(510 / 25.4 * DPI))  # poppler rounds up
    detections = {d.tag_id: d for d in TagDetector(decimate=8.0, threads=1).detect(gray)}
    assert sorted(detections) == board.tag_ids
    mm_per_px = 25.4 / DPI
    # the board's place on the page is the layout's (15 mm margins), not a fit to the detections
    left, top = written.board_x_mm, written.board_y_mm
    assert (left, top) == (15, 15)
    for tag_id, det in detections.items():
        # OpenCV pixel centres are at integers: a pixel-edge coordinate is corner + 0.5
        corners_mm = (det.corners_px + 0.5) * mm_per_px
        xy = board.tag_corners(tag_id)[:, :2] * 1000
        want = np.column_stack([left + 240 + xy[:, 0], top + 180 - xy[:, 1]])  # TL, TR, BR, BL as printed
        edges = np.linalg.norm(np.roll(corners_mm, -1, axis=0) - corners_mm, axis=1)
        np.testing.assert_allclose(edges, 80.0, atol=0.05)
        np.testing.assert_allclose(corners_mm.mean(axis=0), want.mean(axis=0), atol=0.1)
        np.testing.assert_allclose(corners_mm, want, atol=0.1)  # same order: the official orientation
