"""The simulated lab: room, transmitter, distorters, receiver, device solver and Faro arm.

``Lab.measure`` is the whole chain for TRUE receiver2transmitter poses: field of the
transmitter and the metal it magnetises -> the receiver's imperfect coils -> noise ->
the device's ideal-dipole solver -> (optionally) the FOB's 14-bit output words.

Time: a lab with ``[[moving_object]]`` tables changes with simulated time, so every call
takes an optional ``t_s`` (scalar or one time per pose, seconds on the clock the trajectory
and the FOB emulator share). ``t_s=None`` is the static room (no moving object has entered
yet); a lab without moving objects ignores ``t_s`` and gives bit-identical results either way.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from arreg.calib import rotations as rot
from arreg.tracking.fob.scaling import UNIT_FULL_SCALE, quantize, quantize_position_m
from arreg.tracking.sim.config import load_lab_config
from arreg.calib.physics.dipole import field_of_sources
from arreg.tracking.sim.distorters import FloorImage, InducedLine, InducedSphere, MovingSphere, combined_sources
from arreg.tracking.sim.faro import SimFaroArm, faro_from_config
from arreg.tracking.sim.receiver import Receiver
from arreg.calib.physics.ideal_solver import solve_pose


@dataclass
class Lab:
    """A configured lab (build with :meth:`from_toml`). Positions are metres in the transmitter frame."""

    name: str
    measurement_rate_hz: float
    receiver: Receiver
    transmitter_matrix: np.ndarray
    distorters: tuple
    faro: SimFaroArm
    hemisphere: str = "lower"
    solver_iterations: int = 8
    config: dict = field(default_factory=dict)  # validated TOML (operator, volume, survey tables)
    path: Path | None = None
    moving: tuple = ()  # MovingSphere objects: the room over time
    _sources: tuple = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self._sources = combined_sources(self.distorters, np.asarray(self.transmitter_matrix, float))

    @classmethod
    def from_toml(cls, path: str | os.PathLike) -> "Lab":
        """Load a lab file; ``InputError`` naming the file and key on any bad value."""
        cfg = load_lab_config(path)
        distorters: list = []
        if cfg["floor"] is not None:
            distorters.append(FloorImage(**cfg["floor"]))
        distorters += [InducedLine(**{k: tuple(v) if k.endswith("_m") else v for k, v in c.items()}) for c in cfg["conduit"]]
        distorters += [InducedSphere(tuple(c["position_m"]), c["polarizability_m3"])
                       for c in cfg["crt"] + cfg["metal_object"]]
        moving = tuple(MovingSphere(tuple(c["from_m"]), tuple(c["to_m"]), c["polarizability_m3"], c["enters_at_s"],
                                    c["duration_s"]) for c in cfg["moving_object"])
        rc = cfg["receiver"]
        return cls(name=cfg["name"], measurement_rate_hz=cfg["device"]["measurement_rate_hz"],
                   receiver=Receiver(rc["serial"], np.asarray(rc["coil_matrix"]), rc["field_noise"]),
                   transmitter_matrix=np.asarray(cfg["transmitter"]["coil_matrix"]), distorters=tuple(distorters),
                   faro=faro_from_config(cfg["faro"]), hemisphere=cfg["device"]["hemisphere"],
                   solver_iterations=cfg["device"]["solver_iterations"], config=cfg, path=Path(path),
                   moving=moving)

    @property
    def receiver_serial(self) -> str:
        """Identifies the receiver's coil imperfection (corrections are per receiver)."""
        return self.receiver.serial

    def with_receiver(self, receiver: Receiver) -> "Lab":
        """The same room with another receiver plugged in."""
        return replace(self, receiver=receiver)

    def true_field(self, position_m: ArrayLike, t_s: ArrayLike | None = None) -> np.ndarray:
        """Field matrices (N, 3, 3) at positions (N, 3): column j = field of transmitter dipole j
        plus what it induces in the room's metal, transmitter frame; at time(s) ``t_s`` (None: static)."""
        p = np.asarray(position_m, float).reshape(-1, 3)
        out = field_of_sources(p, *self._sources)
        if t_s is None or not self.moving:
            return out
        t = np.broadcast_to(np.asarray(t_s, float).reshape(-1) if np.ndim(t_s) else float(t_s), (len(p),))
        for obj in self.moving:
            here = obj.present(t)
            if here.any():  # readings before it enters never see it: bit-identical to the static room
                out[here] += obj.field_at(p[here], t[here], self.transmitter_matrix)
        return out

    def sense(self, position_m: ArrayLike, quat_wxyz: ArrayLike, normals: ArrayLike | None = None,
              t_s: ArrayLike | None = None) -> np.ndarray:
        """The receiver's coil readings (N, 3, 3) at true poses; ``normals`` (N, 3, 3) standard normals or None."""
        return self.receiver.sense(self.true_field(position_m, t_s), np.asarray(quat_wxyz, float).reshape(-1, 4),
                                   normals)

    def measure(self, position_m: ArrayLike, quat_wxyz: ArrayLike, rng: np.random.Generator,
                quantize: bool = True, t_s: ArrayLike | None = None) -> tuple[np.ndarray, np.ndarray]:
        """What the FOB reports, (N, 3) m and (N, 4) wxyz, for TRUE receiver2transmitter poses (N, 3), (N, 4)
        at simulated time(s) ``t_s`` (scalar or (N,); None: the static room).

        A pose outside the configured hemisphere is reported mirrored through the transmitter
        (``-p``, same rotation), as the real device does: a dipole field cannot tell them apart.
        """
        n = np.asarray(position_m).reshape(-1, 3).shape[0]
        return self.measure_from_normals(position_m, quat_wxyz, rng.standard_normal((n, 3, 3)), quantize, t_s)

    def measure_from_normals(self, position_m: ArrayLike, quat_wxyz: ArrayLike, normals: ArrayLike | None,
                             quantize: bool = True, t_s: ArrayLike | None = None) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`measure` with the noise given as standard normals (N, 3, 3) (None: noise-free).

        Lets a caller draw each sample's noise from its own generator (resumable sessions).
        """
        pos, quat = solve_pose(self.sense(position_m, quat_wxyz, normals, t_s), self.hemisphere,
                               self.solver_iterations)
        if quantize:
            pos, quat = quantize_output(pos, quat)
        return pos, quat

    def position_error_m(self, position_m: ArrayLike, quat_wxyz: ArrayLike, t_s: ArrayLike | None = None) -> np.ndarray:
        """TRUE position error (N,) m of the noise-free, unquantised report at time(s) ``t_s``:
        what the distortion does to a reading then, without the noise of any one reading."""
        p = np.asarray(position_m, float).reshape(-1, 3)
        return np.linalg.norm(self.measure_from_normals(p, quat_wxyz, None, False, t_s)[0] - p, axis=1)

    def added_position_error_m(self, position_m: ArrayLike, quat_wxyz: ArrayLike, t_s: ArrayLike) -> np.ndarray:
        """How far (N,) m the noise-free report at time(s) ``t_s`` is from the static room's: the
        error the moving objects add, which a model fitted before they came cannot remove."""
        p = np.asarray(position_m, float).reshape(-1, 3)
        now = self.measure_from_normals(p, quat_wxyz, None, False, t_s)[0]
        return np.linalg.norm(now - self.measure_from_normals(p, quat_wxyz, None, False)[0], axis=1)


def quantize_output(position_m: np.ndarray, quat_wxyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The FOB's 14-bit words: positions on the ERT's 144-inch scale, quaternion elements on 1.0.

    The quaternion is renormalised afterwards as a host does (the rounding moves its norm < 2e-4).
    """
    q = quantize(rot.canonical(quat_wxyz), UNIT_FULL_SCALE)
    return quantize_position_m(position_m), rot.normalize(q)
