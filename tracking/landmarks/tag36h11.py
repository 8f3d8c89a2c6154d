"""The tag36h11 AprilTags as printed: one source for the simulator's texture and the board print.

Bits come from ``cv2.aruco``'s ``DICT_APRILTAG_36h11``, whose code words are the official ones
but which ``generateImageMarker`` draws rotated by 180 degrees relative to the AprilTag
reference images (``apriltag_to_image`` in the AprilTag C library); we rotate them back, so that
the detector's corner order and pose frame match the fixture's layout
(:mod:`arreg.tracking.landmarks.layout`). ``tests/tracking/landmarks/test_tag36h11.py`` pins the
orientation against the official code words.
"""
from __future__ import annotations

import functools

import cv2
import numpy as np

N_TAGS = 587
CELLS = 8  # black border + 6x6 data; the white quiet zone around it is the fixture's, not ours


@functools.lru_cache(maxsize=N_TAGS)
def _cells(tag_id: int) -> np.ndarray:
    dictionary = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11)
    img = cv2.aruco.generateImageMarker(dictionary, tag_id, CELLS, borderBits=1)
    black = img[::-1, ::-1] < 128
    black.setflags(write=False)
    return black


def tag36h11_cells(tag_id: int) -> np.ndarray:
    """Black cells (8, 8) bool of tag ``tag_id`` in the official orientation.

    Row 0 is the top of the tag as printed, column 0 its left; the outer ring is the black
    border (all True), the inner 6x6 the code word. Read-only (cached).
    """
    if not (isinstance(tag_id, (int, np.integer)) and 0 <= tag_id < N_TAGS):
        raise ValueError(f"tag36h11 ids are 0..{N_TAGS - 1}, got {tag_id!r}")
    return _cells(int(tag_id))


def tag36h11_image(tag_id: int, cell_px: int) -> np.ndarray:
    """Official tag36h11 image of one tag: 8x8 cells of ``cell_px`` pixels, uint8 gray (0 black, 255 white)."""
    block = np.ones((cell_px, cell_px), np.uint8)
    return np.kron(np.where(tag36h11_cells(tag_id), 0, 255).astype(np.uint8), block)
