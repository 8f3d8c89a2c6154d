"""The simulated head rig: where the camera sits on the receiver, where the fixture is, and
a head trajectory that keeps the fixture in view.

World frame = the tracker's transmitter frame (X forward, Y right, Z down, metres). The
seated user's head is ~0.5 m below and ~0.4 m ahead of the transmitter (the FOB's
``head`` trajectory region); the camera looks forward and down at a board tilted up on a
table about 0.5 m away, as in the paper's Figure 2 set-up.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from arreg.app.render.lab_scene import TABLE_TOP_Z_M, look_at
from arreg.calib import rotations as rot
from arreg.calib.transforms import invert_transform, transform_from
from arreg.tracking.fob.trajectory import Trajectory

VIEW_DOWN_DEG = 40.0  # camera pitch below the receiver's forward axis
BOARD_TILT_DEG = 30.0  # board propped up toward the user
VIEW_DISTANCE_M = 0.5
HEAD_CENTRE_M = np.array([0.40, 0.0, 0.50])


def default_cam2receiver() -> np.ndarray:
    """The simulated HMD's TRUE ``cam2receiver`` (4, 4): camera 4 cm above and 3 cm ahead of
    the receiver, looking 40 deg down, with a small mounting error (1.5 deg) so that nothing
    is axis-aligned by accident."""
    a = np.radians(VIEW_DOWN_DEG)
    z = np.array([np.cos(a), 0.0, np.sin(a)])
    x = np.array([0.0, 1.0, 0.0])
    r = np.column_stack([x, np.cross(z, x), z])
    mount = rot.matrix_from_quat(rot.quat_from_rotvec(np.radians([0.8, -1.0, 0.7])))
    return transform_from(mount @ r, [0.03, 0.005, -0.04])


def _view_direction_world() -> np.ndarray:
    a = np.radians(VIEW_DOWN_DEG)
    return np.array([np.cos(a), 0.0, np.sin(a)])


def default_room2world() -> np.ndarray:
    """Room (z up, origin on the floor below the table) to transmitter frame (Z down): room x ->
    world Y, room y -> world X, room z -> world -Z; the board centre lands 0.5 m along the
    mean view direction of the camera."""
    r = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
    cam_centre = HEAD_CENTRE_M + default_cam2receiver()[:3, 3]
    board_world = cam_centre + VIEW_DISTANCE_M * _view_direction_world()
    return transform_from(r, board_world - r @ default_board2room()[:3, 3])


def default_board2room(fixture_height_m: float = 0.36) -> np.ndarray:
    """Board on the table, tilted about its x axis toward the user (room -y), bottom edge on the table."""
    t = np.radians(BOARD_TILT_DEG)
    r = np.array([[1.0, 0.0, 0.0], [0.0, np.cos(t), -np.sin(t)], [0.0, np.sin(t), np.cos(t)]])
    return transform_from(r, [0.0, 0.0, TABLE_TOP_Z_M + 0.001 + fixture_height_m / 2 * np.sin(t)])


@dataclass(frozen=True)
class Rig:
    """TRUE geometry of the simulated set-up (all (4, 4)); ``eye_centre_m`` (3,) is where the
    head's camera sways around (None: 0.5 m below and 0.4 m ahead of the transmitter plus the
    camera's offset); ``camera`` and ``sensor`` the rig's own camera, if it has one."""

    cam2receiver: np.ndarray
    room2world: np.ndarray
    board2room: np.ndarray
    eye_centre_m: np.ndarray | None = None
    camera: object = None
    sensor: object = None

    @classmethod
    def default(cls) -> "Rig":
        return cls(default_cam2receiver(), default_room2world(), default_board2room())

    @classmethod
    def from_head_rig(cls, path=None, view_tilt_deg: float = 30.0) -> "Rig":
        """The head-camera tool's simulated rig (``assets/fixtures/head_rig.toml``, read by
        :class:`arreg.app.render.head_rig.HeadRig`): same camera, bracket, room and board, so its
        calibration results can be fed to the pipeline. The head sits ``VIEW_DISTANCE_M`` from
        the board, ``view_tilt_deg`` off its normal toward the reader's side (board -y)."""
        from arreg.app.render.head_rig import DEFAULT_RIG, HeadRig

        h = HeadRig.from_toml(path or DEFAULT_RIG)
        board2world = h.room2transmitter @ h.board2room()
        a = np.radians(view_tilt_deg)
        eye = board2world[:3, :3] @ (VIEW_DISTANCE_M * np.array([0.0, -np.sin(a), np.cos(a)])) + board2world[:3, 3]
        return cls(h.cam2receiver, h.room2transmitter, h.board2room(), eye, h.camera, h.sensor)

    @property
    def board2world(self) -> np.ndarray:
        return self.room2world @ self.board2room

    def camera_trajectory(self, duration_s: float, rate_hz: float = 240.0, sway_m: float = 0.08,
                          wander_m: float = 0.05, roll_deg: float = 5.0, period_s: float = 10.0) -> np.ndarray:
        """``cam2world`` (N, 4, 4) of a head swaying and looking around the board (the aim point
        wanders over it), sampled at ``rate_hz`` from t = 0; periodic in ``period_s``."""
        t = np.arange(0.0, duration_s + 0.5 / rate_hz, 1.0 / rate_hz)
        w = 2 * np.pi / period_s
        cam_centre = HEAD_CENTRE_M + self.cam2receiver[:3, 3] if self.eye_centre_m is None else self.eye_centre_m
        eye = cam_centre + np.stack([0.3 * sway_m * np.sin(2 * w * t), sway_m * np.sin(w * t),
                                     0.5 * sway_m * np.sin(3 * w * t + 0.3)], axis=-1)
        b = self.board2world
        aim_board = np.stack([wander_m * np.sin(w * t + 1.2), 0.7 * wander_m * np.sin(2 * w * t),
                              np.zeros_like(t)], axis=-1)
        aim = aim_board @ b[:3, :3].T + b[:3, 3]
        out = np.empty((len(t), 4, 4))
        for i in range(len(t)):
            roll = np.radians(roll_deg) * np.sin(3 * w * t[i] + 0.5)
            m = invert_transform(look_at(eye[i], aim[i], (0.0, 0.0, -1.0)))  # image up toward world up (-Z)
            out[i] = m @ transform_from(rot.matrix_from_quat(rot.quat_from_rotvec([0.0, 0.0, roll])), np.zeros(3))
        return t, out

    def receiver_trajectory(self, duration_s: float, **kwargs) -> Trajectory:
        """The TRUE receiver2transmitter trajectory that carries the camera along :meth:`camera_trajectory`."""
        t, cam2world = self.camera_trajectory(duration_s, **kwargs)
        r2w = cam2world @ invert_transform(self.cam2receiver)
        return Trajectory(t, r2w[:, :3, 3], rot.canonical(rot.quat_from_matrix(r2w[:, :3, :3])))

    def station_poses(self, n: int, rng: np.random.Generator, distance_m=(0.4, 0.7),
                      max_tilt_deg: float = 40.0) -> tuple[np.ndarray, np.ndarray]:
        """TRUE ``receiver2transmitter`` and ``cam2world`` (n, 4, 4) of head-camera calibration
        stations on this rig: the camera looks at the board from its front half-space (distance,
        tilt from the board normal, azimuth and image roll at random), so a head-camera
        calibration for this pipeline is made against the same mount and fixture."""
        b = self.board2world
        cam2world = np.empty((n, 4, 4))
        for i in range(n):
            tilt, az = np.radians(rng.uniform(5.0, max_tilt_deg)), rng.uniform(0, 2 * np.pi)
            d = rng.uniform(*distance_m)
            direction = np.array([np.sin(tilt) * np.cos(az), np.sin(tilt) * np.sin(az), np.cos(tilt)])
            aim_board = np.array([*rng.uniform(-0.04, 0.04, 2), 0.0])
            eye = b[:3, :3] @ (aim_board + d * direction) + b[:3, 3]
            roll = np.radians(rng.uniform(-25, 25))
            up = b[:3, :3] @ np.array([-np.sin(roll), np.cos(roll), 0.0])
            cam2world[i] = invert_transform(look_at(eye, b[:3, :3] @ aim_board + b[:3, 3], up))
        return cam2world @ invert_transform(self.cam2receiver), cam2world
