"""The registered overlay: the fixture's grid lines and a virtual object, drawn with
``arreg.app.render`` into the offscreen framebuffer and composited over the video frame.

The virtual grid is the printed grid's own lines (same 3D positions in the board frame), so
a perfectly registered overlay lies exactly on the real lines: every offset seen is
misregistration. The virtual object is a wireframe cube standing on the board (a
registration error shows as the cube floating or sinking).
"""
from __future__ import annotations

import numba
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

    The overlay is a few thin lines (a few % of the pixels): one compiled pass over the pixels
    that skips those without coverage costs a fraction of blending the whole frame, or of
    gathering the covered pixels with numpy. Same float32 formula in the same order (no
    fast-math), so the result is bit-identical (a test checks every overlay and alpha byte).
    The kernel is compiled (or loaded from numba's cache) on its first call, which takes a
    noticeable fraction of a second: :func:`prepare_composite` does that before the first frame.
    """
    out = np.array(frame_rgb, dtype=np.uint8, order="C")
    _blend_covered(out, np.ascontiguousarray(overlay_rgba, dtype=np.uint8))
    return out


def prepare_composite() -> None:
    """Load :func:`composite_sparse`'s kernel now, not during the first frame."""
    composite_sparse(np.zeros((1, 1, 3), np.uint8), np.zeros((1, 1, 4), np.uint8))


@numba.njit(cache=True, nogil=True)
def _blend_covered(frame, overlay):
    """Blend ``overlay`` (H, W, 4) into ``frame`` (H, W, 3) in place where its alpha is not 0."""
    one, half, top = np.float32(1.0), np.float32(0.5), np.float32(255.0)
    for y in range(frame.shape[0]):
        for x in range(frame.shape[1]):
            alpha = overlay[y, x, 3]
            if alpha == 0:
                continue  # frame * 1 + overlay * 0 + 0.5, truncated: the frame's own value
            a = np.float32(alpha) / top
            keep = one - a
            for c in range(3):
                v = np.float32(frame[y, x, c]) * keep + np.float32(overlay[y, x, c]) * a + half
                frame[y, x, c] = np.uint8(min(max(v, np.float32(0.0)), top))
