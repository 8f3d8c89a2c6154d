"""Truth trackers: whatever tells the collector where the receiver really was.

:class:`TruthTracker` is the interface the collector drives: ``read(count)`` returns that many
readings of the device's *own* pose (the Faro arm: ``tip2base``) as one
:class:`~arreg.tracking.readings.TrackerReadings` batch, the magnetic tracker's type with
frames ``tip``/``base``; ``aux`` the auxiliary
transforms that close them into ``receiver2transmitter`` (paper §3.5), and ``describe()``
what goes into the journal. Implementations:

* :class:`SimFaroTruth` — the simulated Faro arm; the simulated operator tells it which
  true poses it will see (:meth:`SimFaroTruth.hold`);
* :class:`ReplayTruth` — readings replayed from a recorded log, in order;
* a real arm's driver implements the same three members.
"""
from __future__ import annotations

import time
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike

from arreg.calib import rotations as rot
from arreg.calib.auxiliary import AuxiliaryTransforms
from arreg.calib.importers.auxiliary_json import aux_to_json
from arreg.tracking.readings import TrackerReadings


class TruthTracker(Protocol):
    """What the collector needs from a truth tracker."""

    aux: AuxiliaryTransforms

    def read(self, count: int) -> TrackerReadings:
        """The next ``count`` readings of the device's own pose (``tip2base``; bird 0), blocking
        as long as the device needs."""
        ...

    def describe(self) -> dict:
        """JSON-able configuration recorded in the collection journal."""
        ...


class SimFaroTruth:
    """The simulated Faro arm (``arreg.tracking.sim.faro.SimFaroArm``) as a truth tracker.

    ``aux`` defaults to the simulator's true transforms; pass estimated ones to collect with a
    calibrated loop (the realistic case). The host clock is the caller's (``clock()``).
    """

    def __init__(self, faro, aux: AuxiliaryTransforms | None = None, clock=time.monotonic):
        self.faro = faro
        self.aux = aux or AuxiliaryTransforms(faro.receiver2tip, faro.base2transmitter)
        self._clock = clock
        self._pending: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []

    def hold(self, true_position_m: ArrayLike, true_quat_wxyz: ArrayLike, normals: ArrayLike) -> None:
        """Queue the TRUE receiver2transmitter poses (n, 3)/(n, 4) of the next n readings and their
        noise draws (n, 6) standard normals (so a sample's noise depends only on the sample)."""
        p = np.asarray(true_position_m, float).reshape(-1, 3)
        q = np.asarray(true_quat_wxyz, float).reshape(-1, 4)
        z = np.asarray(normals, float).reshape(-1, 6)
        self._pending += list(zip(p, q, z))

    def read(self, count: int) -> TrackerReadings:
        if count > len(self._pending):
            raise RuntimeError(f"simulated arm: {count} readings asked, {len(self._pending)} poses held")
        taken, self._pending = self._pending[:count], self._pending[count:]
        p, q, z = (np.array(c) for c in zip(*taken))
        tip_p, tip_e = self.faro.read_from_normals(p, q, z)
        quat = rot.quat_from_euler_zyx(tip_e[:, 0], tip_e[:, 1], tip_e[:, 2])
        return _tip2base(np.full(count, float(self._clock())), tip_p, quat)

    def describe(self) -> dict:
        return {"kind": "simulated-faro", "position_sigma_m": self.faro.position_sigma_m,
                "angle_sigma_rad": self.faro.angle_sigma_rad, "aux": aux_to_json(self.aux)}


class ReplayTruth:
    """Truth readings replayed in order from arrays (e.g. a recorded log of an arm)."""

    def __init__(self, position_m: ArrayLike, quat_wxyz: ArrayLike, t_host_s: ArrayLike | None = None,
                 aux: AuxiliaryTransforms | None = None, name: str = "replay"):
        self._p = np.asarray(position_m, float).reshape(-1, 3)
        self._q = np.asarray(quat_wxyz, float).reshape(-1, 4)
        self._t = np.arange(len(self._p), dtype=float) if t_host_s is None else np.asarray(t_host_s, float).reshape(-1)
        if not (len(self._p) == len(self._q) == len(self._t)):
            raise ValueError("replayed positions, quaternions and times differ in length")
        self.aux = aux or AuxiliaryTransforms.identity()
        self.name = name
        self._next = 0

    def read(self, count: int) -> TrackerReadings:
        lo, hi = self._next, self._next + count
        if hi > len(self._p):
            raise EOFError(f"{self.name}: log ends after {len(self._p)} readings ({count} more asked at {lo})")
        self._next = hi
        return _tip2base(self._t[lo:hi], self._p[lo:hi], self._q[lo:hi])

    def seek(self, index: int) -> None:
        """Continue from reading ``index`` (resuming a replayed session)."""
        self._next = int(index)

    def describe(self) -> dict:
        return {"kind": "replay", "name": self.name, "readings": len(self._p), "aux": aux_to_json(self.aux)}


def _tip2base(t_host_s: np.ndarray, position_m: np.ndarray, quat_wxyz: np.ndarray) -> TrackerReadings:
    """Readings of a one-sensor truth device's own pose."""
    return TrackerReadings(t_host_s, np.zeros(len(t_host_s), dtype=int), position_m, quat_wxyz, src="tip", dst="base")
