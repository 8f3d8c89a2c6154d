"""True receiver trajectories for the emulator: a default head motion and a CSV format.

Trajectory CSV (UTF-8, ``#`` comment lines, header required)::

    t,x,y,z,qw,qx,qy,qz
    0.0,0.40,0.00,0.50,1,0,0,0

``t`` seconds (strictly increasing), ``x y z`` metres in the transmitter frame (X
forward, Y right, Z down, so "below the transmitter" is +Z), ``q`` the unit
receiver2transmitter quaternion. Poses between rows are interpolated (linear / slerp);
the trajectory repeats with period ``t[-1] - t[0]``.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from arreg.calib import rotations as rot
from arreg.calib.errors import InputError
from arreg.tracking.fob.numeric_csv import read_numeric_csv, unit_quaternions

HEADER = ("t", "x", "y", "z", "qw", "qx", "qy", "qz")
NAMES = ("head", "still")


@dataclass(frozen=True)
class Trajectory:
    """Samples t (N,), position_m (N, 3), quat_wxyz (N, 4) of the TRUE receiver pose."""

    t_s: np.ndarray
    position_m: np.ndarray
    quat_wxyz: np.ndarray

    def at(self, t_s) -> tuple[np.ndarray, np.ndarray]:
        """Pose at time(s) ``t_s`` (scalar or (M,)), wrapping around the period:
        positions (..., 3) and quaternions (..., 4)."""
        t = self.t_s
        ts = np.asarray(t_s, dtype=float)
        if len(t) == 1:
            return (np.broadcast_to(self.position_m[0], ts.shape + (3,)).copy(),
                    np.broadcast_to(self.quat_wxyz[0], ts.shape + (4,)).copy())
        tt = t[0] + (ts - t[0]) % (t[-1] - t[0])
        i = np.clip(np.searchsorted(t, tt, side="right") - 1, 0, len(t) - 2)
        f = (tt - t[i]) / (t[i + 1] - t[i])
        p = (1 - f)[..., None] * self.position_m[i] + f[..., None] * self.position_m[i + 1]
        return p, rot.quat_slerp(self.quat_wxyz[i], self.quat_wxyz[i + 1], f)


def head_motion(duration_s: float = 20.0, rate_hz: float = 200.0) -> Trajectory:
    """A smooth, periodic seated-user head motion 0.5 m below and 0.4 m ahead of the
    transmitter: ±10 cm sway, ±5 cm bob, ±30° yaw, ±15° pitch, ±5° roll."""
    t = np.arange(0.0, duration_s + 0.5 / rate_hz, 1.0 / rate_hz)
    w = 2 * np.pi / duration_s
    pos = np.stack([0.4 + 0.05 * np.sin(2 * w * t), 0.10 * np.sin(w * t),
                    0.5 + 0.05 * np.sin(3 * w * t + 0.3)], axis=-1)
    q = rot.quat_from_euler_zyx(np.radians(30) * np.sin(w * t), np.radians(15) * np.sin(2 * w * t + 1.0),
                                np.radians(5) * np.sin(3 * w * t))
    return Trajectory(t, pos, rot.canonical(q))


def still() -> Trajectory:
    return Trajectory(np.array([0.0]), np.array([[0.4, 0.0, 0.5]]), rot.IDENTITY_WXYZ[None].copy())


def load_trajectory(name_or_path: str) -> Trajectory:
    """A named trajectory (``head``, ``still``) or a trajectory CSV."""
    if name_or_path == "head":
        return head_motion()
    if name_or_path == "still":
        return still()
    return read_trajectory(name_or_path)


def read_trajectory(path: str | Path) -> Trajectory:
    a, linenos, _ = read_numeric_csv(path, HEADER, "trajectory")
    if len(a) == 0:
        raise InputError(path, None, "no trajectory rows")
    quat = unit_quaternions(path, a[:, 4:], linenos)
    bad = np.flatnonzero(np.diff(a[:, 0]) <= 0)
    if bad.size:
        raise InputError(path, f"line {linenos[bad[0] + 1]}", "time must increase strictly")
    return Trajectory(a[:, 0], a[:, 1:4], quat)
