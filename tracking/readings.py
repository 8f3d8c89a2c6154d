"""A batch of tracker readings: the one container from a device driver to the pipeline.

A tracker delivers readings in batches: one read of the serial port gives the records that
arrived (usually one per bird), a tracker log is one batch, a POINT reply is one. A batch of
one is still a batch; nothing downstream restacks per-record objects.

Frames and units: ``position_m`` is the receiver origin in the transmitter frame (metres),
``quat_wxyz`` the unit quaternion ``q_receiver2transmitter`` (scalar first). The device
boundary that made the batch (the record decoder, a file reader) has already normalised it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TrackerReadings:
    """N readings.

    Parameters
    ----------
    t_host_s : (N,) host clock when the reading's bytes were read, seconds.
    bird : (N,) int, the sensor's bus address (0 for a standalone bird).
    position_m : (N, 3), or None when the output format has no position.
    quat_wxyz : (N, 4) receiver2transmitter, or None when the format has no orientation.
    button : (N,) int button bytes, or None without BUTTON MODE.
    """

    t_host_s: np.ndarray
    bird: np.ndarray
    position_m: np.ndarray | None
    quat_wxyz: np.ndarray | None
    button: np.ndarray | None = None

    def __post_init__(self) -> None:
        n = len(self.t_host_s)
        for name, width in (("bird", None), ("position_m", 3), ("quat_wxyz", 4), ("button", None)):
            value = getattr(self, name)
            if value is None:
                continue
            shape = (n,) if width is None else (n, width)
            if np.shape(value) != shape:
                raise ValueError(f"{name} has shape {np.shape(value)}, expected {shape}")

    @classmethod
    def empty(cls, position: bool = True, orientation: bool = True) -> "TrackerReadings":
        return cls(np.zeros(0), np.zeros(0, dtype=int), np.zeros((0, 3)) if position else None,
                   np.zeros((0, 4)) if orientation else None)

    @classmethod
    def concat(cls, batches: list["TrackerReadings"]) -> "TrackerReadings":
        """One batch of every reading of ``batches``, in order (they must share a format)."""
        if not batches:
            return cls.empty()

        def join(name):
            parts = [getattr(b, name) for b in batches]
            if all(p is None for p in parts):
                return None
            if any(p is None for p in parts):
                raise ValueError(f"cannot join batches with and without {name}")
            return np.concatenate(parts)

        return cls(*(join(n) for n in ("t_host_s", "bird", "position_m", "quat_wxyz", "button")))

    def __len__(self) -> int:
        return len(self.t_host_s)

    def __getitem__(self, index) -> "TrackerReadings":
        """A batch of the readings ``index`` selects (a slice, a boolean mask or indices);
        an integer gives a batch of one."""
        if isinstance(index, (int, np.integer)):
            index = slice(index, index + 1 if index != -1 else None)

        def pick(value):
            return None if value is None else value[index]

        return TrackerReadings(self.t_host_s[index], self.bird[index], pick(self.position_m),
                               pick(self.quat_wxyz), pick(self.button))

    def birds(self) -> list[int]:
        """The bird addresses present, lowest first."""
        return sorted(int(b) for b in np.unique(self.bird))

    def of_bird(self, bird: int) -> "TrackerReadings":
        return self[self.bird == bird]
