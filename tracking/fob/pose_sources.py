"""Where the emulator's poses come from: what each bird REPORTS at time t.

:class:`PoseSource` is the protocol: ``poses_at(t_s, birds)`` returns, per bird, the
reported ``receiver2transmitter`` pose (metres, scalar-first), already distorted by the
simulated lab but not quantised (the codec quantises). Three sources:

* :class:`TrajectorySource`: the receivers follow a :class:`Trajectory` of TRUE poses
  (bird ``k`` is offset by :data:`BIRD_SPACING_M` along +Y from the first) and every
  measurement goes through the lab;
* :class:`PushedPoseSource`: the collection tool (the simulated Faro arm) pushes the
  current true pose of each bird; every measurement of it goes through the lab, so
  repeated POINTs give fresh noise;
* :class:`LatestPoseSource`: no lab at all; each bird reports the last pose published for it
  (the FOB proxy's corrected poses of a real device, :mod:`arreg.tracking.fob.proxy`).

A lab is anything with ``measure(true_pos (N,3), true_quat (N,4), rng, quantize=False,
t_s=None) -> (pos, quat)`` and ``measurement_rate_hz``; ``t_s`` (scalar or (N,)) is the
simulated time of each measurement, the trajectory's clock, so a lab whose metal moves
(``[[moving_object]]``) changes over a run: ``arreg.tracking.sim.lab.Lab`` or
:class:`IdealLab` (no distortion, no noise) when a perfect tracker is wanted.
"""
from __future__ import annotations

import math
from typing import Protocol, Sequence

import numpy as np

from arreg.calib import rotations as rot
from arreg.tracking.fob.trajectory import Trajectory

BIRD_SPACING_M = 0.1


class PoseSource(Protocol):
    measurement_rate_hz: float

    def poses_at(self, t_s: float, birds: Sequence[int]) -> list[tuple[np.ndarray, np.ndarray]]:
        ...


class IdealLab:
    """A lab without distortion or noise: reports the true pose."""

    def __init__(self, measurement_rate_hz: float = 103.3):
        self.measurement_rate_hz = measurement_rate_hz

    def measure(self, true_pos, true_quat, rng=None, quantize=False, t_s=None):
        return np.array(true_pos, dtype=float), rot.canonical(np.array(true_quat, dtype=float))


def load_lab(name_or_path: str):
    """``"ideal"`` gives :class:`IdealLab`; anything else is a lab TOML for ``arreg.tracking.sim``."""
    if name_or_path == "ideal":
        return IdealLab()
    from arreg.tracking.resources import lab_path
    from arreg.tracking.sim.lab import Lab  # the simulated lab (tracking/sim), loaded only when asked for

    return Lab.from_toml(lab_path(name_or_path))


class _LabSource:
    def __init__(self, lab, rng: np.random.Generator):
        self.lab = lab
        self.rng = rng
        self.measurement_rate_hz = float(lab.measurement_rate_hz)

    def _measure(self, pos: np.ndarray, quat: np.ndarray, t_s=None) -> list[tuple[np.ndarray, np.ndarray]]:
        p, q = self.lab.measure(np.atleast_2d(pos), np.atleast_2d(quat), self.rng, quantize=False, t_s=t_s)
        return list(zip(np.asarray(p, float).reshape(-1, 3), np.asarray(q, float).reshape(-1, 4)))


class TrajectorySource(_LabSource):
    """Receivers following ``trajectory`` (bird index k offset k * 0.1 m along +Y)."""

    def __init__(self, trajectory: Trajectory, lab, rng: np.random.Generator):
        super().__init__(lab, rng)
        self.trajectory = trajectory

    def true_poses_at(self, t_s, birds: Sequence[int]) -> tuple[np.ndarray, np.ndarray]:
        """TRUE poses at time(s) ``t_s`` (scalar or (M,)): positions (..., n_birds, 3), quaternions (..., n_birds, 4)."""
        p, q = self.trajectory.at(t_s)
        offsets = np.arange(len(birds))[:, None] * np.array([0.0, BIRD_SPACING_M, 0.0])
        return p[..., None, :] + offsets, np.repeat(q[..., None, :], len(birds), axis=-2)

    def poses_at(self, t_s, birds):
        return self._measure(*self.true_poses_at(float(t_s), birds), t_s=float(t_s))

    def poses_at_times(self, times_s: Sequence[float], birds: Sequence[int]) -> list[list[tuple[np.ndarray, np.ndarray]]]:
        """:meth:`poses_at` for many times in one lab call (the emulator's stream blocks)."""
        times = np.asarray(times_s, dtype=float)
        p, q = self.true_poses_at(times, birds)
        n = len(birds)
        flat = self._measure(p.reshape(-1, 3), q.reshape(-1, 4), t_s=np.repeat(times, n))
        return [flat[i * n:(i + 1) * n] for i in range(len(times_s))]


class PushedPoseSource(_LabSource):
    """The true pose of each bird is whatever was last pushed (default: 0.5 m below)."""

    DEFAULT = (np.array([0.0, 0.0, 0.5]), rot.IDENTITY_WXYZ)
    PRE_DRAW = 12

    def __init__(self, lab, rng: np.random.Generator):
        super().__init__(lab, rng)
        self._true: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._drawn: dict[tuple, list] = {}

    def push(self, bird: int, position_m, quat_wxyz) -> None:
        """Set the TRUE receiver2transmitter pose of ``bird`` (its FBB address)."""
        self._true[bird] = (np.asarray(position_m, float).reshape(3), rot.normalize(np.asarray(quat_wxyz, float).reshape(4)))
        self._drawn.clear()

    def poses_at(self, t_s, birds):
        # The true pose is fixed between pushes, so measurements of it are drawn in blocks
        # (one lab call per PRE_DRAW readings: the paper's 11 POINTs per sample cost one call).
        key = tuple(birds)
        if not self._drawn.get(key):
            true = [self._true.get(b, self.DEFAULT) for b in birds]
            pos = np.tile(np.array([p for p, _ in true]), (self.PRE_DRAW, 1))
            quat = np.tile(np.array([q for _, q in true]), (self.PRE_DRAW, 1))
            # The block is drawn at the time of its first reading: a moving object moves < 0.1 s late.
            flat = self._measure(pos, quat, t_s=float(t_s))
            n = len(birds)
            self._drawn[key] = [flat[i * n:(i + 1) * n] for i in range(self.PRE_DRAW)][::-1]
        return self._drawn[key].pop()


class LatestPoseSource:
    """Each bird reports the pose last published for it, whatever the time asked.

    :meth:`publish` may be called from another thread than the one reading: a pose is stored
    as one tuple in one dict slot (a single atomic assignment), so neither side waits for the
    other. Before a bird's first publication it reports :attr:`DEFAULT` (0.5 m below the
    transmitter, identity); :meth:`has` tells whether real data exists, for a caller that
    prefers the FOB's "no data" error to a made-up pose.
    """

    DEFAULT = PushedPoseSource.DEFAULT

    def __init__(self, measurement_rate_hz: float):
        self.measurement_rate_hz = float(measurement_rate_hz)
        self._latest: dict[int, tuple[np.ndarray, np.ndarray, float]] = {}

    def publish(self, bird: int, position_m, quat_wxyz, t_s: float) -> None:
        """The latest ``receiver2transmitter`` pose of ``bird`` (metres, scalar-first) at host time ``t_s``.

        Copied, so the caller may reuse its buffers."""
        p = np.array(position_m, dtype=float).reshape(3)
        w, x, y, z = quat_wxyz.tolist() if isinstance(quat_wxyz, np.ndarray) else map(float, quat_wxyz)
        n = math.sqrt(w * w + x * x + y * y + z * z)  # rot.normalize's bits, without numpy's per-call cost
        if n == 0:
            raise ValueError("zero-length quaternion")
        self._latest[int(bird)] = (p, np.array((w / n, x / n, y / n, z / n)), float(t_s))

    def has(self, birds: Sequence[int]) -> bool:
        """Whether every bird of ``birds`` has been published at least once."""
        return all(b in self._latest for b in birds)

    def latest(self, bird: int) -> tuple[np.ndarray, np.ndarray, float] | None:
        """``(position_m, quat_wxyz, t_s)`` last published for ``bird`` (None: none yet)."""
        return self._latest.get(bird)

    def poses_at(self, t_s, birds):
        out = []
        for b in birds:
            latest = self._latest.get(b)
            out.append(self.DEFAULT if latest is None else latest[:2])
        return out
