"""The simulated head rig: a camera rigid on the tracker receiver, looking at the fixed board.

Stands in for the real procedure of the head-to-camera calibration: hold the HMD at
several stations around the board; at each, the tracker reports the receiver pose and the
camera grabs a frame. Truth (``cam2receiver``, ``board2transmitter``) is kept for checks.
"""
from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from arreg.app.render.lab_scene import TABLE_TOP_Z_M, look_at
from arreg.app.render.sensor import SensorModel
from arreg.app.render.sim_camera import SimulatedCamera
from arreg.calib import rotations as rot
from arreg.calib.errors import InputError
from arreg.calib.transforms import invert_transform, transform_from, transform_from_pq
from arreg.tracking.camera.model import CameraModel
from arreg.tracking.landmarks.layout import Fixture, read_toml
from arreg.tracking.resources import ASSETS_DIR

DEFAULT_RIG = ASSETS_DIR / "fixtures" / "head_rig.toml"


def _pose(d: dict, path, key: str) -> np.ndarray:
    try:
        p = np.asarray(d[key]["position_m"], float).reshape(3)
        e = np.radians(np.asarray(d[key]["euler_zyx_deg"], float).reshape(3))
    except (KeyError, TypeError, ValueError) as exc:
        raise InputError(path, f"[{key}]", f"need position_m (3) and euler_zyx_deg (3): {exc}") from None
    return transform_from_pq(p, rot.quat_from_euler_zyx(*e))


@dataclass
class HeadRig:
    """Truth and settings of the simulated rig (see ``assets/fixtures/head_rig.toml``)."""

    camera: CameraModel
    sensor: SensorModel
    cam2receiver: np.ndarray
    room2transmitter: np.ndarray
    board_height_m: float
    distance_m: tuple[float, float]
    max_tilt_deg: float
    max_roll_deg: float

    @classmethod
    def from_toml(cls, path: str | os.PathLike = DEFAULT_RIG) -> "HeadRig":
        d = read_toml(path)
        try:
            c, s, st = d["camera"], d["sensor"], d["stations"]
            camera = CameraModel(np.asarray(c["K"], float), np.asarray(c["dist"], float), int(c["width"]),
                                 int(c["height"]))
            sensor = SensorModel(float(s["exposure"]), float(s["blur_sigma_px"]), float(s["read_noise"]),
                                 float(s["shot_noise"]))
            return cls(camera, sensor, _pose(d, path, "cam2receiver"), _pose(d, path, "room2transmitter"),
                       float(d["board"]["height_above_table_m"]), tuple(st["distance_m"]),
                       float(st["max_tilt_deg"]), float(st["max_roll_deg"]))
        except (KeyError, TypeError, ValueError) as exc:
            raise InputError(path, None, f"bad or missing rig setting: {exc!r}") from None

    def board2room(self) -> np.ndarray:
        return transform_from(np.eye(3), [0.0, 0.0, TABLE_TOP_Z_M + self.board_height_m])


@dataclass
class SimStations:
    """What the simulated procedure produced: true poses and frames."""

    receiver2transmitter_true: np.ndarray  # (N, 4, 4)
    world2cam_true: np.ndarray  # (N, 4, 4), world = transmitter
    frames: list[np.ndarray]


def simulate_stations(rig: HeadRig, fixture: Fixture, n: int, rng: np.random.Generator,
                      sim: SimulatedCamera | None = None) -> tuple[SimulatedCamera, SimStations]:
    """Render ``n`` stations around the board (world = transmitter frame)."""
    sim = sim or SimulatedCamera(rig.camera, fixture, rig.sensor, room2world=rig.room2transmitter,
                                 board2room=rig.board2room())
    poses, b = [], sim.board2world
    while len(poses) < n:
        tilt = np.radians(rng.uniform(10.0, rig.max_tilt_deg))
        az = rng.uniform(0, 2 * np.pi)
        d = rng.uniform(*rig.distance_m)
        eye = np.array([np.sin(tilt) * np.cos(az), np.sin(tilt) * np.sin(az), np.cos(tilt)]) * d
        aim = np.array([*rng.uniform(-0.04, 0.04, 2), 0.0])
        roll = np.radians(rng.uniform(-rig.max_roll_deg, rig.max_roll_deg))
        up = np.array([-np.sin(roll), np.cos(roll), 0.0])
        w2c = look_at(b[:3, :3] @ (aim + eye) + b[:3, 3], b[:3, :3] @ aim + b[:3, 3], b[:3, :3] @ up)
        corners = sim.camera.project_from(w2c @ b, fixture.all_tag_corners()[1].reshape(-1, 3))
        inside = np.all((corners > 5) & (corners < np.array(sim.camera.size) - 6), axis=1)
        if inside.mean() >= 0.5:  # at least half the tag corners in view
            poses.append(w2c)
    w2c = np.array(poses)
    r2t = invert_transform(w2c) @ invert_transform(rig.cam2receiver)
    frames = [sim.capture(p, rng) for p in w2c]
    return sim, SimStations(r2t, w2c, frames)
