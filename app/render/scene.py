"""What the renderer draws: textured planar quads and flat-coloured line strips.

Everything is planar because the lab is (board, table, walls, printed grid): the exact
image position of every drawn feature is then ``CameraModel.project_from`` of its 3D
point, which is what lets overlay error be measured against the render.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike


@dataclass(frozen=True)
class TexturedQuad:
    """A rectangle with an image printed on its front.

    Parameters
    ----------
    name : unique within a scene (textures are cached by it).
    quad2world : shape (4, 4). Quad frame: origin at the centre, x right, y up (as the
        texture is viewed), z out of the printed face; metres.
    size_m : (width, height), metres.
    texture : shape (rows, cols, 3 or 4), uint8; row 0 is the top edge (y = +height/2).
    anisotropy : anisotropic filtering. Keeps printed features sharp at oblique views (a
        rendered chessboard's corners come out measurably more accurate with 4x or more; figures
        in ``benchmarks/RESULTS.md``) but doubles llvmpipe's time on large surfaces, so only
        measured prints should ask for it.
    """

    name: str
    quad2world: np.ndarray
    size_m: tuple[float, float]
    texture: np.ndarray
    tint: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    anisotropy: float = 1.0

    def corners_world(self) -> np.ndarray:
        """Corners (4, 3) TL, TR, BR, BL in world coordinates."""
        w, h = self.size_m
        c = np.array([[-w / 2, h / 2, 0], [w / 2, h / 2, 0], [w / 2, -h / 2, 0], [-w / 2, -h / 2, 0]])
        return c @ self.quad2world[:3, :3].T + self.quad2world[:3, 3]


@dataclass(frozen=True)
class Lines:
    """Line segments drawn as thin ribbons lying in a plane (e.g. a grid on the board).

    Parameters
    ----------
    segments_world : shape (N, 2, 3), segment end points, metres.
    normal_world : shape (3,), normal of the plane the ribbons lie in.
    width_m : ribbon width, metres (a printed or virtual line has a physical width).
    rgba : colour, 0..1.
    """

    name: str
    segments_world: np.ndarray
    normal_world: np.ndarray
    width_m: float
    rgba: tuple[float, float, float, float] = (0.0, 1.0, 0.0, 1.0)

    def triangles(self) -> np.ndarray:
        """Vertices (N*6, 3) of two triangles per segment."""
        s = np.asarray(self.segments_world, dtype=float)
        d = s[:, 1] - s[:, 0]
        side = np.cross(np.asarray(self.normal_world, float), d)
        side *= (self.width_m / 2) / np.linalg.norm(side, axis=1, keepdims=True)
        a, b = s[:, 0] - side, s[:, 0] + side
        c, e = s[:, 1] + side, s[:, 1] - side
        return np.stack([a, b, c, a, c, e], axis=1).reshape(-1, 3)


@dataclass
class Scene:
    """Quads drawn first (depth-tested), then lines (depth-tested, small offset toward the
    camera so ribbons lying on a quad win)."""

    quads: list[TexturedQuad] = field(default_factory=list)
    lines: list[Lines] = field(default_factory=list)
    background_rgba: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)


def grid_segments(xs: ArrayLike, ys: ArrayLike, plane2world: ArrayLike) -> np.ndarray:
    """Segments (N, 2, 3) of a grid with lines at ``x in xs`` and ``y in ys`` in a plane's
    frame (z = 0), spanning the grid's extent, expressed in world coordinates."""
    xs, ys = np.asarray(xs, float), np.asarray(ys, float)
    v = [[(x, ys.min(), 0), (x, ys.max(), 0)] for x in xs]
    h = [[(xs.min(), y, 0), (xs.max(), y, 0)] for y in ys]
    seg = np.array(v + h, dtype=float)
    m = np.asarray(plane2world, dtype=float)
    return seg @ m[:3, :3].T + m[:3, 3]
