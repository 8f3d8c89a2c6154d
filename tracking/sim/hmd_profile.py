"""Outside-looking-in receiver orientations: the receiver as the HMD rig holds it over the board.

The paper (§6) proposes a table "built from samples that are taken in these restricted
orientations" for applications where the user looks at an object on a tabletop. This is the
collection side of that: the operator holds the receiver as the head rig
(``assets/fixtures/head_rig.toml``, the rig ``arreg.app.render.head_rig.simulate_stations``
renders) carries it — camera looking down at the board from a tilt off vertical in
``[10 deg, max_tilt_deg]``, any azimuth around it, image roll within ``max_roll_deg`` — widened
by ``spread_deg`` on each side so the set covers the rig's aim jitter and a user's head.

Only orientations are restricted; positions stay the operator's (the whole calibrated
volume), so a position-indexed table built from these samples has data everywhere.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from arreg.calib import rotations as rot
from arreg.calib.errors import InputError
from arreg.calib.input_files import load_toml
from arreg.tracking.resources import ASSETS_DIR

DEFAULT_RIG = ASSETS_DIR / "fixtures" / "head_rig.toml"
MIN_TILT_DEG = 10.0  # the rig's stations never look straight down (degenerate hand-eye)
DEFAULT_SPREAD_DEG = 10.0


@dataclass(frozen=True)
class HmdProfile:
    """The restricted orientation set, in the transmitter frame.

    ``cam2receiver_wxyz`` rotates camera into receiver axes, ``board2transmitter_wxyz`` board
    (= room) axes into transmitter axes; angles in degrees at this config boundary.
    """

    cam2receiver_wxyz: np.ndarray  # (4,)
    board2transmitter_wxyz: np.ndarray  # (4,)
    min_tilt_deg: float
    max_tilt_deg: float
    max_roll_deg: float

    @classmethod
    def from_rig(cls, path: str | Path = DEFAULT_RIG, spread_deg: float = DEFAULT_SPREAD_DEG) -> "HmdProfile":
        d = load_toml(path)  # a syntax error is located: line, column
        try:
            c2r = rot.quat_from_euler_zyx(*np.radians(np.asarray(d["cam2receiver"]["euler_zyx_deg"], float)))
            r2t = rot.quat_from_euler_zyx(*np.radians(np.asarray(d["room2transmitter"]["euler_zyx_deg"], float)))
            st = d["stations"]
            max_tilt, max_roll = float(st["max_tilt_deg"]), float(st["max_roll_deg"])
        except KeyError as exc:
            raise InputError(path, f"key {exc.args[0]}", "missing (needed by the hmd orientation profile)") from None
        except (TypeError, ValueError) as exc:
            raise InputError(path, None, f"bad head rig for the hmd orientation profile: {exc}") from None
        # board2room is a pure translation (the board lies flat on the table), so board axes = room axes
        return cls(c2r, r2t, max(0.0, MIN_TILT_DEG - spread_deg), min(89.0, max_tilt + spread_deg),
                   min(180.0, max_roll + spread_deg))

    def orientations(self, uniforms: np.ndarray) -> np.ndarray:
        """Receiver2transmitter quaternions (..., 4) from uniforms (..., 3): azimuth of the eye
        around the board, tilt of the eye off vertical, image roll — each uniform in its range."""
        u = np.asarray(uniforms, float)
        az = (2.0 * u[..., 0] - 1.0) * np.pi
        tilt = np.radians(self.min_tilt_deg + u[..., 1] * (self.max_tilt_deg - self.min_tilt_deg))
        roll = np.radians((2.0 * u[..., 2] - 1.0) * self.max_roll_deg)
        # look_at (arreg.app.render.lab_scene) in the board frame: OpenCV camera, z from the eye to the board
        z = -np.stack([np.sin(tilt) * np.cos(az), np.sin(tilt) * np.sin(az), np.cos(tilt)], axis=-1)
        up = np.stack([-np.sin(roll), np.cos(roll), np.zeros_like(roll)], axis=-1)
        x = np.cross(z, up)
        x /= np.linalg.norm(x, axis=-1, keepdims=True)  # |z.up| <= sin(89 deg): never degenerate
        y = np.cross(z, x)
        q_c2b = rot.quat_from_matrix(np.stack([x, y, z], axis=-1))
        q_c2t = rot.quat_multiply(self.board2transmitter_wxyz, q_c2b)
        return rot.quat_multiply(q_c2t, rot.quat_conjugate(self.cam2receiver_wxyz))

    def contains(self, receiver2transmitter_wxyz: np.ndarray) -> np.ndarray:
        """(...,) bool: the camera of a receiver orientation (..., 4) is inside the set's tilt range
        (roll and azimuth are checked loosely through the tilt alone: the set spans all azimuths)."""
        q_c2b = rot.quat_multiply(rot.quat_conjugate(self.board2transmitter_wxyz),
                                  rot.quat_multiply(receiver2transmitter_wxyz, self.cam2receiver_wxyz))
        view = rot.rotate(q_c2b, np.array([0.0, 0.0, 1.0]))
        tilt = np.degrees(np.arccos(np.clip(-view[..., 2], -1.0, 1.0)))
        return (tilt >= self.min_tilt_deg - 1e-6) & (tilt <= self.max_tilt_deg + 1e-6)
