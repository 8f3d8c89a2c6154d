"""A batch of tracker readings: the one container from a device driver to the pipeline.

A tracker delivers readings in batches: one read of the serial port gives the records that
arrived (usually one per bird), a POINT reply is one, a tracker log is one, so is what a truth
tracker returns for a sample. A batch of one is still a batch; nothing downstream restacks
per-record objects, and a batch is deliberately not iterable record by record (index it, or
use its arrays).

Frames and units: each reading is the pose of frame ``src`` in frame ``dst``: ``position_m``
the origin of ``src`` in ``dst`` (metres), ``quat_wxyz`` the unit quaternion ``q_src2dst``
(scalar first). For the magnetic tracker that is ``receiver2transmitter``; a truth tracker
reports its own pose (the Faro arm: ``tip2base``). The boundary that made the batch (the
record decoder, a file reader) has already normalised the quaternions; nothing downstream
normalises them again.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable

import numpy as np

from arreg.calib.transforms import Pose

_ARRAYS = ("t_host_s", "bird", "position_m", "quat_wxyz", "button", "t_sender_s", "t_read_s")


@dataclass(frozen=True)
class TrackerReadings:
    """N readings.

    Parameters
    ----------
    t_host_s : (N,) host clock when the reading was received, seconds: one time per reading,
        strictly increasing per sensor from a live source (several readings of one read of the
        port are back-dated, :mod:`arreg.tracking.receive_times`).
    bird : (N,) int, the sensor's bus address (0 for a standalone bird or a one-sensor device).
    position_m : (N, 3), or None when the output format has no position.
    quat_wxyz : (N, 4) ``src2dst``, or None when the format has no orientation.
    button : (N,) int button bytes, or None without BUTTON MODE.
    t_sender_s : (N,) the sender's own stamp of each reading (seconds since 1970 UTC, e.g. an
        OpenIGTLink message's header timestamp), or None for a device that sends none (the FOB).
    src, dst : the frames (``receiver``/``transmitter`` for the magnetic tracker).
    t_read_s : (N,) host clock when the read that delivered the reading returned (its bytes
        were read; ``t_host_s`` is not later, but for a tie broken by a microsecond), or None
        when that is ``t_host_s`` (a file). What a latency from "bytes read" is measured from.
    """

    t_host_s: np.ndarray
    bird: np.ndarray
    position_m: np.ndarray | None
    quat_wxyz: np.ndarray | None
    button: np.ndarray | None = None
    t_sender_s: np.ndarray | None = None
    src: str = "receiver"
    dst: str = "transmitter"
    t_read_s: np.ndarray | None = None

    def __post_init__(self) -> None:
        n = len(self.t_host_s)
        for name, width in (("bird", None), ("position_m", 3), ("quat_wxyz", 4), ("button", None),
                            ("t_sender_s", None), ("t_read_s", None)):
            value = getattr(self, name)
            if value is None:
                continue
            shape = (n,) if width is None else (n, width)
            if np.shape(value) != shape:
                raise ValueError(f"{name} has shape {np.shape(value)}, expected {shape}")

    __iter__ = None  # one batch, not a sequence of per-record objects

    @classmethod
    def empty(cls, position: bool = True, orientation: bool = True) -> "TrackerReadings":
        return cls(np.zeros(0), np.zeros(0, dtype=int), np.zeros((0, 3)) if position else None,
                   np.zeros((0, 4)) if orientation else None)

    @classmethod
    def concat(cls, batches: Iterable["TrackerReadings"]) -> "TrackerReadings":
        """One batch of every reading of ``batches``, in order (they must share a format and frames)."""
        batches = list(batches)
        if not batches:
            return cls.empty()
        frames = {(b.src, b.dst) for b in batches}
        if len(frames) > 1:
            raise ValueError(f"cannot join batches of different frames: {sorted(frames)}")

        def join(name):
            parts = [getattr(b, name) for b in batches]
            if name == "t_read_s" and any(p is not None for p in parts):  # None: read at t_host_s
                parts = [b.t_host_s if p is None else p for b, p in zip(batches, parts)]
            if all(p is None for p in parts):
                return None
            if any(p is None for p in parts):
                raise ValueError(f"cannot join batches with and without {name}")
            return np.concatenate(parts)

        return cls(**{n: join(n) for n in _ARRAYS}, src=batches[0].src, dst=batches[0].dst)

    def __len__(self) -> int:
        return len(self.t_host_s)

    def __getitem__(self, index) -> "TrackerReadings":
        """A batch of the readings ``index`` selects (a slice, a boolean mask or indices);
        an integer gives a batch of one."""
        if isinstance(index, (int, np.integer)):
            n = len(self)
            if not -n <= index < n:
                raise IndexError(f"reading {index} of a batch of {n}")
            index = slice(index % n, index % n + 1)

        def pick(value):
            return None if value is None else value[index]

        return TrackerReadings(**{n: pick(getattr(self, n)) for n in _ARRAYS}, src=self.src, dst=self.dst)

    def read_times_s(self) -> np.ndarray:
        """(N,) when each reading's bytes were read: ``t_read_s``, or ``t_host_s`` without it."""
        return self.t_host_s if self.t_read_s is None else self.t_read_s

    def birds(self) -> list[int]:
        """The bird addresses present, lowest first."""
        return sorted(int(b) for b in np.unique(self.bird))

    def of_bird(self, bird: int) -> "TrackerReadings":
        return self[self.bird == bird]

    def pose(self, i: int) -> Pose:
        """Reading ``i`` as a :class:`~arreg.calib.transforms.Pose` named ``src2dst``."""
        if self.position_m is None or self.quat_wxyz is None:
            raise ValueError("these readings' format lacks position or orientation")
        return Pose(self.position_m[i], self.quat_wxyz[i], self.src, self.dst)
