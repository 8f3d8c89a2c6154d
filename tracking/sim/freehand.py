"""A freehand operator: a person carrying a rigid body from station to station and holding it.

Unlike :mod:`arreg.tracking.sim.operator` (one Faro sample at a time), this is a continuous
trajectory of the TRUE ``receiver2transmitter`` pose, for trackers that stream: hold still for
``dwell_s`` at a station (with the lab operator's hand tremor), then move to the next one in
``move_s`` seconds along a minimum-jerk profile (position straight, rotation by slerp), and so
on. Stations are uniform in a box (default: the lab's calibrated ``[volume]``) at orientations
drawn as a person holds the body (:func:`arreg.tracking.sim.operator.human_orientations`).

Deterministic given ``seed``; :meth:`FreehandPath.pose_at` is batched over times.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from arreg.calib import rotations as rot
from arreg.tracking.sim.operator import human_orientations


def _min_jerk(s: np.ndarray) -> np.ndarray:
    """0 -> 1 with zero velocity and acceleration at both ends (Flash & Hogan 1985)."""
    return s ** 3 * (10.0 - 15.0 * s + 6.0 * s * s)


@dataclass(frozen=True)
class FreehandPath:
    """Stations and timing of a freehand session (build with :meth:`generate`).

    ``start_s`` (S,) is when station i's hold begins (trajectory time, seconds from 0), held for
    ``dwell_s``, then ``move_s`` (S,) to station i + 1.
    """

    position_m: np.ndarray  # (S, 3) station positions, transmitter frame
    quat_wxyz: np.ndarray  # (S, 4) station orientations, receiver2transmitter
    start_s: np.ndarray  # (S,)
    move_s: np.ndarray  # (S,)
    dwell_s: float
    tremor_amplitude_m: float
    tremor_angle_rad: float
    tremor_hz: float
    tremor_phase: np.ndarray  # (6,)

    @classmethod
    def generate(cls, lab, seed: int = 0, stations: int = 5000, dwell_s: float = 0.6,
                 move_s: tuple[float, float] = (0.4, 0.9), volume: tuple[ArrayLike, ArrayLike] | None = None
                 ) -> "FreehandPath":
        """``stations`` stations in ``volume`` ((min, max) corners, m; default the lab's
        ``[volume]``) of the lab below the transmitter, dwell ``dwell_s``, moves of
        ``move_s`` = (shortest, longest) seconds."""
        cfg = lab.config["operator"]
        lo, hi = (np.asarray(v, float) for v in (volume or (lab.config["volume"]["min_m"],
                                                            lab.config["volume"]["max_m"])))
        if np.any(hi <= lo):
            raise ValueError(f"station volume min {lo.tolist()} is not below max {hi.tolist()}")
        rng = np.random.default_rng([seed, 0x0F7])
        pos = lo + (hi - lo) * rng.random((stations, 3))
        quat = human_orientations(rng.random((stations, 3)), cfg)
        moves = rng.uniform(move_s[0], move_s[1], stations)
        start = np.concatenate([[0.0], np.cumsum(dwell_s + moves[:-1])])
        return cls(pos, quat, start, moves, float(dwell_s), float(cfg["tremor_amplitude_m"]),
                   float(np.radians(cfg["tremor_angle_deg"])), float(cfg["tremor_hz"]),
                   rng.random(6) * 2.0 * np.pi)

    @property
    def duration_s(self) -> float:
        return float(self.start_s[-1] + self.dwell_s)

    def station_windows(self) -> np.ndarray:
        """(S, 2) start and end of each station's hold."""
        return np.column_stack([self.start_s, self.start_s + self.dwell_s])

    def pose_at(self, t_s: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """TRUE receiver2transmitter positions (K, 3) and quaternions (K, 4) at times (K,)
        (clamped to the session's span)."""
        t = np.clip(np.asarray(t_s, float).reshape(-1), 0.0, self.duration_s)
        i = np.clip(np.searchsorted(self.start_s, t, side="right") - 1, 0, len(self.start_s) - 1)
        j = np.minimum(i + 1, len(self.start_s) - 1)
        s = np.clip((t - self.start_s[i] - self.dwell_s) / self.move_s[i], 0.0, 1.0)
        s = np.where(j > i, _min_jerk(s), 0.0)
        pos = self.position_m[i] + s[:, None] * (self.position_m[j] - self.position_m[i])
        quat = rot.quat_slerp(self.quat_wxyz[i], self.quat_wxyz[j], s)
        w = 2.0 * np.pi * self.tremor_hz * t[:, None]
        pos = pos + self.tremor_amplitude_m * np.sin(w + self.tremor_phase[:3])
        turn = rot.quat_from_rotvec(self.tremor_angle_rad * np.sin(w + self.tremor_phase[3:]))
        return pos, rot.quat_multiply(turn, quat)
