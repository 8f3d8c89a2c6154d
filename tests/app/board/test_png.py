"""The PNG print: pixel size and pHYs at --dpi, tags that decode where the TOML puts them, and the
same look as the simulator's texture (grid hidden under quiet zones and circles alike)."""
import struct
import zlib

import numpy as np
import pytest

from arreg.app.board.layout import board_page
from arreg.app.board.png import render
from arreg.app.board.printing import print_board
from arreg.app.render.fixture_texture import fixture_texture
from arreg.tracking.landmarks.apriltags import TagDetector
from arreg.tracking.landmarks.layout import DEFAULT_FIXTURE

DPI = 150


def chunks(data: bytes):
    """{type: payload} of a PNG's chunks, CRCs checked."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    out, i = {}, 8
    while i < len(data):
        (n,) = struct.unpack(">I", data[i:i + 4])
        kind, payload = data[i + 4:i + 8], data[i + 8:i + 8 + n]
        assert struct.unpack(">I", data[i + 8 + n:i + 12 + n])[0] == zlib.crc32(kind + payload)
        out.setdefault(kind.decode(), payload)
        i += 12 + n
    return out


@pytest.fixture(scope="module")
def png(tmp_path_factory):
    out = tmp_path_factory.mktemp("png") / "board.png"
    return print_board(DEFAULT_FIXTURE, out, dpi=DPI), out


def test_pixel_size_and_physical_resolution(png):
    written, path = png
    c = chunks(path.read_bytes())
    width, height = struct.unpack(">II", c["IHDR"][:8])
    assert (width, height) == (round(510 / 25.4 * DPI), round(415 / 25.4 * DPI)) == written.pixels
    px_per_m_x, px_per_m_y, unit = struct.unpack(">IIB", c["pHYs"])
    assert unit == 1 and px_per_m_x == px_per_m_y == round(DPI / 0.0254)


def test_tags_decode_where_the_toml_puts_them(png, board):
    from PIL import Image

    written, path = png
    gray = np.asarray(Image.open(path).convert("L"))
    detections = TagDetector(decimate=2.0, threads=1).detect(gray)
    assert [d.tag_id for d in detections] == board.tag_ids
    for det in detections:
        corners_mm = (det.corners_px + 0.5) * 25.4 / DPI
        xy = board.tag_corners(det.tag_id)[:, :2] * 1000
        want = np.column_stack([written.board_x_mm + 240 + xy[:, 0], written.board_y_mm + 180 - xy[:, 1]])
        np.testing.assert_allclose(corners_mm, want, atol=0.1)


def test_board_looks_like_the_simulators_texture(board):
    """At the texture's resolution the printed board is the simulated one pixel for pixel, except
    along grid-line edges (the texture rounds the 1.2 mm lines to 4 whole texels) and circle rims
    (cv2's anti-aliased circles come out ~0.5 px fatter than the exact area coverage)."""
    tpm = board.texels_per_m
    page = board_page(board, "caption")
    img = render(page, dpi=tpm / 1000 * 25.4)
    k = tpm / 1000
    r0, c0 = int(round(page.board_y_mm * k)), int(round(page.board_x_mm * k))
    printed = img[r0:r0 + int(round(board.height_m * tpm)), c0:c0 + int(round(board.width_m * tpm))].astype(int)
    simulated = fixture_texture(board).astype(int)
    assert printed.shape == simulated.shape
    differ = np.abs(printed - simulated).max(axis=2) > 40
    edges = np.zeros_like(differ)
    for x in board.grid_xs():
        c = int(round((x + board.width_m / 2) * tpm))
        edges[:, max(0, c - 3):c + 3] = True
    for y in board.grid_ys():
        r = int(round((board.height_m / 2 - y) * tpm))
        edges[max(0, r - 3):r + 3, :] = True
    rows, cols = np.mgrid[0:differ.shape[0], 0:differ.shape[1]] + 0.5
    for circle in board.circles:
        d = np.hypot(cols - (circle.centre_m[0] + board.width_m / 2) * tpm,
                     rows - (board.height_m / 2 - circle.centre_m[1]) * tpm)
        for radius in (circle.outer_radius_m, circle.inner_radius_m):
            edges |= np.abs(d - radius * tpm) < 1.5
    assert edges.mean() < 0.12 and differ.any()  # the exclusion stays a thin minority
    assert not differ[~edges].any()
    # grid crossings the fixture calls hidden (tags' quiet zones, circles) are hidden on both
    xy = np.column_stack([g.ravel() for g in np.meshgrid(board.grid_xs()[1:-1], board.grid_ys()[1:-1])])
    cols = np.round((xy[:, 0] + board.width_m / 2) * tpm).astype(int)
    rows = np.round((board.height_m / 2 - xy[:, 1]) * tpm).astype(int)
    hidden = board.covered_by_tag(xy)
    assert hidden.any() and (~hidden).any()
    for image in (printed, simulated):
        is_grid = np.all(np.abs(image[rows, cols] - board.grid_rgb) < 20, axis=1)
        np.testing.assert_array_equal(is_grid, ~hidden)
