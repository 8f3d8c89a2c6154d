"""The simulated lab's video camera: render the lab from a pose, then apply the sensor.

Also knows the truth a real camera never tells: where every fixture feature really is
in the frame, which is what the accuracy tests and the misregistration metrics compare to.
"""
from __future__ import annotations

import moderngl
import numpy as np
from numpy.typing import ArrayLike

from arreg.app.render.context import create_context
from arreg.app.render.lab_scene import lab_scene, look_at
from arreg.app.render.renderer import Renderer
from arreg.app.render.sensor import SensorModel
from arreg.tracking.camera.model import CameraModel
from arreg.tracking.landmarks.layout import Fixture


class SimulatedCamera:
    """Parameters
    ----------
    camera : intrinsics of the simulated camera (its truth).
    fixture : the board to print.
    sensor : exposure, blur and noise applied to every capture.
    room2world, board2room : see :func:`arreg.app.render.lab_scene.lab_scene`.
    ctx : a GL context to share; one is created if omitted.
    """

    def __init__(self, camera: CameraModel, fixture: Fixture, sensor: SensorModel = SensorModel(),
                 room2world: ArrayLike = np.eye(4), board2room: ArrayLike | None = None,
                 ctx: moderngl.Context | None = None, samples: int = 4, seed: int = 0):
        self.camera, self.fixture, self.sensor = camera, fixture, sensor
        self.lab = lab_scene(fixture, room2world, board2room, seed)
        self.renderer = Renderer(ctx or create_context(), camera, samples=samples)

    @property
    def board2world(self) -> np.ndarray:
        return self.lab.board2world

    def render_ideal(self, world2cam: ArrayLike) -> np.ndarray:
        """The noise-free render (RGB uint8)."""
        return self.renderer.render(self.lab.scene, world2cam)

    def capture(self, world2cam: ArrayLike, rng: np.random.Generator) -> np.ndarray:
        """A frame as the camera would deliver it (RGB uint8)."""
        return self.sensor.apply(self.render_ideal(world2cam), rng)

    def board2cam(self, world2cam: ArrayLike) -> np.ndarray:
        return np.asarray(world2cam, float) @ self.board2world

    def true_tag_corners(self, world2cam: ArrayLike, tag_id: int) -> np.ndarray:
        """Pixels (4, 2), TL, TR, BR, BL, of a tag's corners in the frame at ``world2cam``."""
        return self.camera.project_from(self.board2cam(world2cam), self.fixture.tag_corners(tag_id))

    def board_views(self, n: int, rng: np.random.Generator, distance_m: tuple[float, float] = (0.45, 0.8),
                    max_tilt_deg: float = 40.0, jitter_m: float = 0.05) -> np.ndarray:
        """``world2cam`` (n, 4, 4) of views of the board from its front: distance, tilt away
        from the board normal and aim point drawn at random, image roll +-30 degrees."""
        out = []
        b = self.board2world
        for _ in range(n):
            tilt = np.radians(rng.uniform(5.0, max_tilt_deg))
            az = rng.uniform(0, 2 * np.pi)
            d = rng.uniform(*distance_m)
            direction_board = np.array([np.sin(tilt) * np.cos(az), np.sin(tilt) * np.sin(az), np.cos(tilt)])
            aim_board = np.array([*rng.uniform(-jitter_m, jitter_m, 2), 0.0])
            eye = b[:3, :3] @ (aim_board + d * direction_board) + b[:3, 3]
            aim = b[:3, :3] @ aim_board + b[:3, 3]
            roll = np.radians(rng.uniform(-30, 30))
            up_board = np.array([-np.sin(roll), np.cos(roll), 0.0])
            out.append(look_at(eye, aim, b[:3, :3] @ up_board))
        return np.array(out)
