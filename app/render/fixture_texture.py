"""Print the calibration fixture (grid, tag36h11 tags, circles) into a texture.

Tag images come from :mod:`arreg.tracking.landmarks.tag36h11` (official bits and orientation),
the same source ``arreg board print`` prints from, so the simulated board is the printed one.
"""
from __future__ import annotations

import cv2
import numpy as np

from arreg.app.render.scene import TexturedQuad
from arreg.tracking.landmarks.layout import Fixture
from arreg.tracking.landmarks.tag36h11 import tag36h11_image

_SUBPIXEL_BITS = 4


def _texel(fixture: Fixture, x_m: float, y_m: float) -> tuple[float, float]:
    """Texture (column, row) edge coordinates of a board point (row 0 at the top edge)."""
    return ((x_m + fixture.width_m / 2) * fixture.texels_per_m, (fixture.height_m / 2 - y_m) * fixture.texels_per_m)


def fixture_texture(fixture: Fixture) -> np.ndarray:
    """RGB uint8 image of the printed board, ``texels_per_m`` resolution."""
    tpm = fixture.texels_per_m
    w, h = int(round(fixture.width_m * tpm)), int(round(fixture.height_m * tpm))
    img = np.empty((h, w, 3), np.uint8)
    img[:] = fixture.board_rgb
    half_w = max(1, int(round(fixture.grid_line_width_m * tpm / 2)))
    for x in fixture.grid_xs():
        c = int(round(_texel(fixture, x, 0)[0]))
        img[:, max(0, c - half_w):c + half_w] = fixture.grid_rgb
    for y in fixture.grid_ys():
        r = int(round(_texel(fixture, 0, y)[1]))
        img[max(0, r - half_w):r + half_w, :] = fixture.grid_rgb
    cell = int(round(fixture.tag_size_m / 8 * tpm))
    quiet = int(round(fixture.quiet_zone_m * tpm))
    for tag_id, centre in fixture.tag_centres_m.items():
        c0, r0 = (int(round(v)) for v in _texel(fixture, centre[0] - fixture.tag_size_m / 2,
                                                 centre[1] + fixture.tag_size_m / 2))
        img[r0 - quiet:r0 + 8 * cell + quiet, c0 - quiet:c0 + 8 * cell + quiet] = 255
        img[r0:r0 + 8 * cell, c0:c0 + 8 * cell] = tag36h11_image(tag_id, cell)[..., None]
    scale = 1 << _SUBPIXEL_BITS
    for circle in fixture.circles:
        # texel centres sit at +0.5 of their edge coordinate; cv2 draws in centre coordinates
        u, v = (np.array(_texel(fixture, *circle.centre_m)) - 0.5) * scale
        centre = (int(round(u)), int(round(v)))
        for radius, rgb in ((circle.outer_radius_m, circle.outer_rgb), (circle.inner_radius_m, circle.inner_rgb)):
            cv2.circle(img, centre, int(round(radius * tpm * scale)), rgb, -1, cv2.LINE_AA, _SUBPIXEL_BITS)
    return img


def board_quad(fixture: Fixture, board2world: np.ndarray, name: str = "board") -> TexturedQuad:
    """The printed board as a quad at ``board2world`` (4, 4)."""
    return TexturedQuad(name, np.asarray(board2world, float), (fixture.width_m, fixture.height_m),
                        fixture_texture(fixture), anisotropy=16.0)
