"""The AR overlay: the fixture's grid drawn from any (possibly wrong) camera pose.

Composite it over a video frame with :func:`arreg.app.render.renderer.composite`. The drawn
features' exact image positions are ``camera.project_from(world2cam, grid_feature_points)``
for the same ``world2cam`` the overlay was rendered with (a test checks line centres
against that projection).
"""
from __future__ import annotations

import numpy as np

from arreg.app.render.scene import Lines, Scene, grid_segments
from arreg.tracking.landmarks.layout import Fixture


def grid_overlay(fixture: Fixture, board2world: np.ndarray, rgba=(0.1, 1.0, 0.2, 0.85),
                 width_m: float | None = None) -> Scene:
    """Virtual grid lines registered to the board's printed grid, on a transparent background."""
    segs = grid_segments(fixture.grid_xs(), fixture.grid_ys(), board2world)
    normal = np.asarray(board2world, float)[:3, 2]
    width = fixture.grid_line_width_m if width_m is None else width_m
    return Scene([], [Lines("grid_overlay", segs, normal, width, tuple(rgba))], (0.0, 0.0, 0.0, 0.0))


def grid_feature_points(fixture: Fixture, board2world: np.ndarray) -> np.ndarray:
    """World points (N, 3) of the visible grid intersections (not under tags or circles)."""
    m = np.asarray(board2world, float)
    return fixture.grid_points() @ m[:3, :3].T + m[:3, 3]
