"""Metal in the room, as dipole sources excited by the transmitter.

The ERT's field is pulsed DC: the device samples after eddy currents in conductors have
decayed, so what distorts it is *ferromagnetic* metal magnetised by the transmitter's own
field (Earth's field is measured with the transmitter off and subtracted, so permanent
magnetisation cancels). Each distorter is therefore linear in the transmitter's moments and
reduces to dipole sources (position, 3×3 moment matrix) for :func:`dipole.field_of_sources`.
First-order (Born) model: distorters are magnetised by the transmitter alone, not by each
other — their fields are a few per cent of the transmitter's, so the second order is ~1e-3.

Polarisabilities use the module's units (moment = polarisability × field, no 1/4π): a
highly permeable sphere of radius a has polarisability a³; a long rod of cross-section A and
effective susceptibility χ has χA/(4π) per metre along its axis.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from arreg.calib.physics.dipole import dipole_tensor


@dataclass(frozen=True)
class FloorImage:
    """A permeable floor plane ``z = depth_m`` (transmitter frame, Z down) as one image dipole.

    For a half-space of relative permeability μ the image of a dipole at height h is at the
    mirror point (2h below it) with moment ``k (-m_x, -m_y, +m_z)``, ``k = (μ-1)/(μ+1)``: the
    tangential components flip and the normal one is kept (field lines enter a permeable
    surface at right angles). ``coefficient`` is that effective k (a raised floor of steel
    panels over a void is far from a solid half-space, so k < 1).
    """

    depth_m: float
    coefficient: float

    def sources(self, transmitter_matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        position = np.array([[0.0, 0.0, 2.0 * self.depth_m]])
        moment = self.coefficient * np.diag([-1.0, -1.0, 1.0]) @ transmitter_matrix
        return position, moment[None]


@dataclass(frozen=True)
class InducedLine:
    """A straight steel pipe (electrical conduit) from ``start_m`` to ``end_m``, as ``segments``
    induced dipoles. A thin rod magnetises mostly along its axis (demagnetising factor ≈ 0),
    hence separate axial and transverse polarisabilities per metre (m²)."""

    start_m: tuple[float, float, float]
    end_m: tuple[float, float, float]
    segments: int
    axial_polarizability_m2: float
    transverse_polarizability_m2: float

    def sources(self, transmitter_matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        a, b = np.asarray(self.start_m, float), np.asarray(self.end_m, float)
        length = np.linalg.norm(b - a)
        axis = (b - a) / length
        t = (np.arange(self.segments) + 0.5) / self.segments
        positions = a + t[:, None] * (b - a)
        ds = length / self.segments
        along = np.outer(axis, axis)
        polar = ds * (self.axial_polarizability_m2 * along + self.transverse_polarizability_m2 * (np.eye(3) - along))
        return positions, polar @ dipole_tensor(positions) @ transmitter_matrix


@dataclass(frozen=True)
class InducedSphere:
    """A compact lump of steel (a CRT's shadow mask, yoke and chassis) as one isotropic induced dipole."""

    position_m: tuple[float, float, float]
    polarizability_m3: float

    def sources(self, transmitter_matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        position = np.asarray(self.position_m, float)[None]
        return position, self.polarizability_m3 * dipole_tensor(position) @ transmitter_matrix


@dataclass(frozen=True)
class MovingSphere:
    """An :class:`InducedSphere` brought into the room: absent before ``enters_at_s``, then at
    ``from_m`` moving in a straight line at constant speed to ``to_m``, reached ``duration_s``
    later and kept there. Times are simulated seconds (the clock the trajectory and the FOB
    emulator share). Absent means absent: before it enters, its field is not even added, so a
    reading then is bit-identical to the room without it."""

    from_m: tuple[float, float, float]
    to_m: tuple[float, float, float]
    polarizability_m3: float
    enters_at_s: float
    duration_s: float

    def present(self, t_s: np.ndarray) -> np.ndarray:
        """Whether it is in the room at times ``t_s`` (N,)."""
        return np.asarray(t_s, float) >= self.enters_at_s

    def position_at(self, t_s: np.ndarray) -> np.ndarray:
        """Positions (N, 3), transmitter frame, at times ``t_s`` (N,) when present."""
        t = np.asarray(t_s, float).reshape(-1)
        frac = np.ones_like(t) if self.duration_s == 0 else np.clip((t - self.enters_at_s) / self.duration_s, 0.0, 1.0)
        a, b = np.asarray(self.from_m, float), np.asarray(self.to_m, float)
        return (1.0 - frac[:, None]) * a + frac[:, None] * b  # exactly from_m, then exactly to_m

    def field_at(self, points_m: np.ndarray, t_s: np.ndarray, transmitter_matrix: np.ndarray) -> np.ndarray:
        """Its induced field matrices (N, 3, 3) at points (N, 3), each at its own time (N,)."""
        s = self.position_at(t_s)
        moment = self.polarizability_m3 * dipole_tensor(s) @ np.asarray(transmitter_matrix, float)
        return dipole_tensor(np.asarray(points_m, float) - s) @ moment


def combined_sources(distorters, transmitter_matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """All sources of a room: the transmitter (origin, ``transmitter_matrix``) then each distorter's."""
    parts = [(np.zeros((1, 3)), np.asarray(transmitter_matrix, float)[None])]
    parts += [d.sources(np.asarray(transmitter_matrix, float)) for d in distorters]
    return np.concatenate([p for p, _ in parts]), np.concatenate([m for _, m in parts])
