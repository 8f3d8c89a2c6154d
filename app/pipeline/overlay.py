"""The registered overlay: the fixture's grid lines and a virtual object, drawn with
``arreg.app.render`` into the offscreen framebuffer and composited over the video frame.

The virtual grid is the printed grid's own lines (same 3D positions in the board frame), so
a perfectly registered overlay lies exactly on the real lines: every offset seen is
misregistration. The virtual object is a wireframe cube standing on the board (a
registration error shows as the cube floating or sinking).
"""
from __future__ import annotations

import numpy as np

from arreg.app.render.renderer import Renderer
from arreg.app.render.scene import Lines, Scene, grid_segments
from arreg.calib.transforms import invert_transform, transform_points
from arreg.tracking.camera.model import CameraModel
from arreg.tracking.landmarks.layout import Fixture

GRID_RGBA = (0.1, 1.0, 0.2, 0.9)
OBJECT_RGBA = (1.0, 0.2, 0.9, 0.95)
LINE_WIDTH_M = 0.0012
CUBE_EDGE_M = 0.05


def _cube_lines(board2world: np.ndarray, centre_xy, edge_m: float) -> list[Lines]:
    """A cube standing on the board, as three ribbon groups (one per face orientation)."""
    h = edge_m / 2
    cx, cy = centre_xy
    c = np.array([[cx + sx * h, cy + sy * h, sz * edge_m] for sz in (0, 1) for sy in (-1, 1) for sx in (-1, 1)])
    rings = [(0, 1), (1, 3), (3, 2), (2, 0)]
    horizontal = [(a + o, b + o) for o in (0, 4) for a, b in rings]
    vertical = [(i, i + 4) for i in range(4)]
    world = transform_points(board2world, c)
    r = board2world[:3, :3]
    seg = lambda pairs: np.array([[world[a], world[b]] for a, b in pairs])  # noqa: E731
    return [Lines("cube_h", seg(horizontal), r[:, 2], LINE_WIDTH_M * 1.5, OBJECT_RGBA),
            Lines("cube_v_x", seg(vertical[:2]), r[:, 1], LINE_WIDTH_M * 1.5, OBJECT_RGBA),
            Lines("cube_v_y", seg(vertical[2:]), r[:, 0], LINE_WIDTH_M * 1.5, OBJECT_RGBA)]


def overlay_scene(fixture: Fixture, board2world: np.ndarray, cube_xy=(0.075, 0.0)) -> Scene:
    """Virtual grid on the board plane plus the cube, over a transparent background."""
    grid = Lines("virtual_grid", grid_segments(fixture.grid_xs(), fixture.grid_ys(), board2world),
                 board2world[:3, 2], LINE_WIDTH_M, GRID_RGBA)
    return Scene([], [grid, *_cube_lines(board2world, cube_xy, CUBE_EDGE_M)], (0.0, 0.0, 0.0, 0.0))


class Overlay:
    """Draws the overlay for a camera pose; ``draw`` and ``read`` are split so the pipeline can
    time GL work and read-back separately."""

    def __init__(self, ctx, camera: CameraModel, fixture: Fixture, board2world: np.ndarray, samples: int = 0):
        self.ctx = ctx
        self.renderer = Renderer(ctx, camera, samples=samples)
        self.scene = overlay_scene(fixture, board2world)

    def draw(self, cam2world: np.ndarray) -> None:
        """GL draw for a camera pose; ``finish`` so the caller's timer sees the GL work here."""
        self.renderer.draw(self.scene, invert_transform(cam2world))
        self.ctx.finish()

    def read(self, into: np.ndarray | None = None) -> np.ndarray:
        """RGBA (H, W, 4) of the last :meth:`draw` (:meth:`Renderer.read`)."""
        return self.renderer.read(into)

    def render(self, cam2world: np.ndarray) -> np.ndarray:
        self.draw(cam2world)
        return self.read()

    def release(self) -> None:
        self.renderer.release()



def composite_sparse(frame_rgb: np.ndarray, overlay_rgba: np.ndarray) -> np.ndarray:
    """:func:`arreg.app.render.renderer.composite`, computed only where the overlay has coverage.

    The overlay is a few thin lines (a few % of the pixels), so only the covered pixels are
    blended. They are found and moved as whole pixels (an RGBA pixel viewed as one little-endian
    uint32 whose top byte is alpha, an RGB pixel as one 3-byte item): numpy's fancy indexing of
    3- and 4-byte rows costs more than the blend. Same float32 formula in the same order as the
    full-frame composite, so the result is bit-identical (a test checks every overlay and alpha byte).
    """
    out = frame_rgb.copy()
    pixels = out.reshape(-1).view(_RGB_PIXEL)
    overlay = np.ascontiguousarray(overlay_rgba).reshape(-1).view("<u4")
    idx = np.flatnonzero(overlay >= 1 << 24)  # alpha > 0
    o = overlay[idx].view(np.uint8).reshape(-1, 4)
    a = o[:, 3:4].astype(np.float32) / 255.0
    blended = pixels[idx].view(np.uint8).reshape(-1, 3).astype(np.float32) * (1 - a) + o[:, :3].astype(np.float32) * a
    pixels[idx] = np.clip(blended + 0.5, 0, 255).astype(np.uint8).reshape(-1).view(_RGB_PIXEL)
    return out


_RGB_PIXEL = np.dtype((np.void, 3))
