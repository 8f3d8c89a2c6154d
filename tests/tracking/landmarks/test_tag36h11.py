"""tag36h11 bits in the official orientation, pinned against the AprilTag C library.

Reference: AprilRobotics/apriltag, ``tag36h11.c`` (``codes[]``, ``bit_x[]``/``bit_y[]``) and
``apriltag.c: apriltag_to_image``, which sets the cell at column ``bit_x[i]``, row ``bit_y[i]``
(counted inside the black border, row 0 at the top of the image) white when bit ``35 - i`` of
the code word is set. The 36 bit positions are four copies of one 9-cell triangle, each turned
90 degrees clockwise about the tag centre; the spot checks below are entries of that table.
"""
import numpy as np
import pytest

from arreg.tracking.landmarks.apriltags import TagDetector
from arreg.tracking.landmarks.tag36h11 import tag36h11_cells, tag36h11_image

# tf->codes[id] in tag36h11.c (a few ids, not the table)
OFFICIAL_CODES = {0: 0x0000000D7E00984B, 1: 0x0000000DDA664CA7, 2: 0x0000000DC4A1C821,
                  100: 0x0000000533FE2404, 586: 0x0000000E8B772FE0}


def official_bit_xy() -> list[tuple[int, int]]:
    """(bit_x[i], bit_y[i]) for i = 0..35 of tag36h11.c."""
    quadrant = [(1, 1), (2, 1), (3, 1), (4, 1), (5, 1), (2, 2), (3, 2), (4, 2), (3, 3)]
    out = []
    for _ in range(4):
        out += quadrant
        quadrant = [(7 - y, x) for x, y in quadrant]  # 90 degrees clockwise in image (y down) axes
    return out


def official_cells(code: int) -> np.ndarray:
    black = np.ones((8, 8), bool)
    for i, (x, y) in enumerate(official_bit_xy()):
        if code >> (35 - i) & 1:
            black[y, x] = False
    return black


def test_bit_positions_match_the_c_table():
    xy = official_bit_xy()
    assert xy[9] == (6, 1) and xy[18] == (6, 6) and xy[27] == (1, 6) and xy[35] == (3, 4)
    assert len(set(xy)) == 36 and all(1 <= v <= 6 for p in xy for v in p)


@pytest.mark.parametrize("tag_id", sorted(OFFICIAL_CODES))
def test_cells_are_the_official_image(tag_id):
    cells = tag36h11_cells(tag_id)
    assert cells.shape == (8, 8) and cells.dtype == bool
    np.testing.assert_array_equal(cells, official_cells(OFFICIAL_CODES[tag_id]))
    # not symmetric: the 180-degree turned image (what cv2 draws) would be a different tag
    assert not np.array_equal(cells, cells[::-1, ::-1])


def test_border_is_black_and_image_is_cells_scaled():
    cells = tag36h11_cells(7)
    assert cells[0].all() and cells[-1].all() and cells[:, 0].all() and cells[:, -1].all()
    img = tag36h11_image(7, 3)
    assert img.shape == (24, 24) and img.dtype == np.uint8
    np.testing.assert_array_equal(img[1::3, 1::3] == 0, cells)
    assert set(np.unique(img)) == {0, 255}


@pytest.mark.parametrize("bad", [-1, 587, 1.0, "3"])
def test_bad_ids_are_refused(bad):
    with pytest.raises(ValueError, match="0..586"):
        tag36h11_cells(bad)


def test_detector_reads_the_id_and_top_left_corner_first():
    cell = 12
    img = np.full((14 * cell, 14 * cell), 255, np.uint8)
    img[3 * cell:11 * cell, 3 * cell:11 * cell] = tag36h11_image(42, cell)
    (det,) = TagDetector(decimate=1.0, threads=1).detect(img)
    assert det.tag_id == 42
    # TL, TR, BR, BL as printed; the tag's outer edges are at 3*cell and 11*cell (pixel edges, OpenCV -0.5)
    lo, hi = 3 * cell - 0.5, 11 * cell - 0.5
    np.testing.assert_allclose(det.corners_px, [[lo, lo], [hi, lo], [hi, hi], [lo, hi]], atol=0.3)
