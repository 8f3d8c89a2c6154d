"""The simulated Faro arm (the truth tracker) and the lab's transformation loop.

Frames: ``transmitter`` (FOB ERT, X forward, Y right, Z down), ``base`` (Faro base, at the
centre of its reference sphere), ``tip`` (Faro tip frame), ``receiver`` (FOB receiver on the
0.3 m plastic rod) and ``frame`` (the wooden Frame under the ceiling, the world). The loop is

    receiver2transmitter = base2transmitter · tip2base · receiver2tip

The arm reports ``tip2base`` as a position (metres) and Euler angles (radians)
``(azimuth, elevation, roll)`` with ``R = Rz(azimuth) Ry(elevation) Rx(roll)`` — the
convention of :func:`arreg.calib.rotations.quat_from_euler_zyx`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from arreg.calib import rotations as rot
from arreg.calib.transforms import Pose, invert_transform, pq_from_transform, transform_from_pq


@dataclass(frozen=True)
class SimFaroArm:
    """The arm, its mount and the lab's fixed transforms (the simulator's truth).

    ``position_sigma_m`` is the per-axis standard deviation of the tip position (Faro: 0.46 mm at
    2σ, taken per axis); ``angle_sigma_rad`` that of each Euler angle. ``reach_m`` and
    ``min_reach_m`` bound the tip's distance from the base; ``reading_rate_hz`` is how fast the
    host can read it.
    """

    base2transmitter: Pose
    receiver2tip: Pose
    frame2transmitter: Pose
    position_sigma_m: float
    angle_sigma_rad: float
    reach_m: float
    min_reach_m: float
    reading_rate_hz: float

    def receiver2transmitter_to_tip2base(self, position_m: ArrayLike, quat_wxyz: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """True tip2base (positions (N, 3), quaternions (N, 4)) for receiver2transmitter poses."""
        r2t = transform_from_pq(np.asarray(position_m, float).reshape(-1, 3), np.asarray(quat_wxyz, float).reshape(-1, 4))
        t2b = invert_transform(self.base2transmitter.as_matrix()) @ r2t @ invert_transform(self.receiver2tip.as_matrix())
        return pq_from_transform(t2b)

    def read(self, receiver2transmitter_position_m: ArrayLike, receiver2transmitter_quat_wxyz: ArrayLike,
             rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """What the arm reports for TRUE receiver poses: tip2base positions (N, 3) m and Euler angles (N, 3) rad."""
        n = np.asarray(receiver2transmitter_position_m).reshape(-1, 3).shape[0]
        return self.read_from_normals(receiver2transmitter_position_m, receiver2transmitter_quat_wxyz,
                                      rng.standard_normal((n, 6)))

    def read_from_normals(self, position_m: ArrayLike, quat_wxyz: ArrayLike, normals: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`read` with the noise given as standard normals (N, 6): 3 position, 3 angle."""
        z = np.asarray(normals, float).reshape(-1, 6)
        tip_p, tip_q = self.receiver2transmitter_to_tip2base(position_m, quat_wxyz)
        euler = rot.euler_zyx_from_quat(tip_q) + self.angle_sigma_rad * z[:, 3:]
        return tip_p + self.position_sigma_m * z[:, :3], euler

    def tip2base_to_receiver2transmitter(self, tip_pos_m: ArrayLike, tip_euler_rad: ArrayLike,
                                         base2transmitter: Pose | None = None,
                                         receiver2tip: Pose | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Resolve the loop for arm readings; the simulator's true transforms unless estimates are given."""
        b2t = (base2transmitter or self.base2transmitter).as_matrix()
        r2tip = (receiver2tip or self.receiver2tip).as_matrix()
        e = np.asarray(tip_euler_rad, float).reshape(-1, 3)
        t2b = transform_from_pq(np.asarray(tip_pos_m, float).reshape(-1, 3),
                                rot.quat_from_euler_zyx(e[:, 0], e[:, 1], e[:, 2]))
        return pq_from_transform(b2t @ t2b @ r2tip)


def pose_from_config(position_m, euler_zyx_deg, src: str, dst: str) -> Pose:
    """A Pose from a TOML position and ``(azimuth, elevation, roll)`` in degrees."""
    az, el, ro = np.radians(np.asarray(euler_zyx_deg, float))
    return Pose(np.asarray(position_m, float), rot.quat_from_euler_zyx(az, el, ro), src, dst)


def faro_from_config(cfg: dict) -> SimFaroArm:
    """The arm described by a validated ``[faro]`` table."""
    return SimFaroArm(
        base2transmitter=pose_from_config(cfg["base_position_m"], cfg["base_euler_zyx_deg"], "base", "transmitter"),
        receiver2tip=pose_from_config(cfg["rod_position_m"], cfg["rod_euler_zyx_deg"], "receiver", "tip"),
        frame2transmitter=pose_from_config(cfg["frame_position_m"], cfg["frame_euler_zyx_deg"], "frame", "transmitter"),
        position_sigma_m=cfg["position_sigma_m"], angle_sigma_rad=float(np.radians(cfg["angle_sigma_deg"])),
        reach_m=cfg["reach_m"], min_reach_m=cfg["min_reach_m"], reading_rate_hz=cfg["reading_rate_hz"])
