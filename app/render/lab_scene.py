"""The simulated lab's "real world": a room, a table and the calibration fixture on it.

Room frame: z up, origin on the floor below the table's centre, metres. The board lies
on the table top (its z = room z) unless a tilt is given. Everything can be placed in any
other world frame (e.g. the tracker transmitter's) with ``room2world``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from arreg.app.render.fixture_texture import board_quad
from arreg.app.render.scene import Scene, TexturedQuad
from arreg.calib.transforms import transform_from
from arreg.tracking.landmarks.layout import Fixture

TABLE_TOP_Z_M = 0.75


def look_at(eye: ArrayLike, target: ArrayLike, up: ArrayLike = (0, 0, 1)) -> np.ndarray:
    """``world2cam`` (4, 4) of an OpenCV camera at ``eye`` looking at ``target`` (world metres),
    image up as close to ``up`` as possible."""
    eye, target, up = (np.asarray(v, float) for v in (eye, target, up))
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    if np.linalg.norm(x) < 1e-9:
        raise ValueError("view direction is parallel to up")
    x /= np.linalg.norm(x)
    y = np.cross(z, x)  # image down
    r_cam2world = np.column_stack([x, y, z])
    return transform_from(r_cam2world.T, -r_cam2world.T @ eye)


def _noise_texture(rng: np.random.Generator, shape: tuple[int, int], base_rgb, amplitude: float,
                   blur_px: float) -> np.ndarray:
    """A smooth random texture (wood, paint, carpet stand-ins) so backgrounds are not flat."""
    import cv2
    n = rng.normal(size=shape).astype(np.float32)
    n = cv2.GaussianBlur(n, (0, 0), blur_px)
    n /= max(1e-6, float(np.std(n)))
    img = np.asarray(base_rgb, np.float32)[None, None, :] * (1 + amplitude * n[..., None])
    return np.clip(img, 0, 255).astype(np.uint8)


@dataclass(frozen=True)
class LabScene:
    """The scene plus where its board is."""

    scene: Scene
    board2world: np.ndarray
    fixture: Fixture


def lab_scene(fixture: Fixture, room2world: ArrayLike = np.eye(4), board2room: ArrayLike | None = None,
              seed: int = 0) -> LabScene:
    """Room (floor, four walls), table and the fixture, in world coordinates.

    Parameters
    ----------
    board2room : (4, 4); default: flat on the table top, centred, print read from -y.
    seed : texture randomness (a fixed lab looks the same every run).
    """
    rng = np.random.default_rng(seed)
    m = np.asarray(room2world, float)
    if board2room is None:
        board2room = transform_from(np.eye(3), [0.0, 0.0, TABLE_TOP_Z_M + 0.001])
    quads = []
    # Room 6 x 6 x 3 m. Each plane: (name, centre, x axis, y axis, size, colour)
    planes = [
        ("floor", (0, 0, 0), (1, 0, 0), (0, 1, 0), (6, 6), (90, 85, 80)),
        ("wall_n", (0, 3, 1.5), (-1, 0, 0), (0, 0, 1), (6, 3), (170, 175, 160)),
        ("wall_s", (0, -3, 1.5), (1, 0, 0), (0, 0, 1), (6, 3), (160, 165, 175)),
        ("wall_e", (3, 0, 1.5), (0, 1, 0), (0, 0, 1), (6, 3), (175, 165, 150)),
        ("wall_w", (-3, 0, 1.5), (0, -1, 0), (0, 0, 1), (6, 3), (150, 160, 165)),
        ("ceiling", (0, 0, 3), (1, 0, 0), (0, -1, 0), (6, 6), (200, 200, 195)),
        ("table", (0, 0, TABLE_TOP_Z_M), (1, 0, 0), (0, 1, 0), (1.6, 0.9), (140, 100, 60)),
    ]
    for name, centre, x, y, size, rgb in planes:
        x, y = np.asarray(x, float), np.asarray(y, float)
        plane2room = transform_from(np.column_stack([x, y, np.cross(x, y)]), centre)
        tex = _noise_texture(rng, (256, int(256 * size[0] / size[1])), rgb, 0.12, 3.0)
        quads.append(TexturedQuad(name, m @ plane2room, size, tex))
    board2world = m @ np.asarray(board2room, float)
    quads.append(board_quad(fixture, board2world))
    return LabScene(Scene(quads, [], (0.1, 0.1, 0.1, 1.0)), board2world, fixture)
