"""The tracker the service reads, opened from ``--port``, with what the proxy and the latency need.

* its bird addresses (``meta()["birds"]``), whether it has an ERT, its measurement rate (what
  the Flock of Birds proxy emulates: a ``sim://`` lab's rate, a real flock's own, else the
  Flock's standard 103.3 Hz);
* :meth:`ServedSource.read_time_s`: when a reading's bytes were read, on ``time.monotonic``:
  its ``t_read_s`` for a real device (the read's own time on ``time.monotonic``, not its
  ``t_host_s``, which the driver back-dates when one read delivered several records); for a
  ``sim://`` source, whose clock is simulated, the wall clock of the read.

A ``sim://`` source is **paced to real time**: its in-process port (which advances a
simulated clock as fast as the host reads) is wrapped so that each read returns no earlier
than its simulated time, counted from when serving starts, comes round on the host's clock.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

from arreg.tracking.tracker_port import Tracker, open_tracker

FOB_RATE_HZ = 103.3  # the Flock of Birds' measurement rate as shipped


class PacedPort:
    """A ``sim://`` port whose reads keep to real time; ``read_wall_s`` is the last read's
    ``time.monotonic``. Everything else is the wrapped port's (its clock stays simulated)."""

    def __init__(self, port):
        self._port = port
        self.sim0_s = port.monotonic()
        self.wall0_s = time.monotonic()
        self.read_wall_s = self.wall0_s
        self.late_reads = 0  # reads that came back after their simulated time (the host fell behind)

    def restart(self) -> None:
        self.sim0_s, self.wall0_s = self._port.monotonic(), time.monotonic()

    def read(self, size: int = 1) -> bytes:
        data = self._port.read(size)
        due = self.wall0_s + (self._port.monotonic() - self.sim0_s)
        ahead = due - time.monotonic()
        if ahead > 0:
            time.sleep(ahead)
        elif ahead < -0.005:
            self.late_reads += 1
        self.read_wall_s = time.monotonic()
        return data

    def __getattr__(self, name):
        return getattr(self._port, name)

    def __setattr__(self, name, value):  # the driver sets timeout, rts ... on the real port
        if name.startswith("_") or name in ("sim0_s", "wall0_s", "read_wall_s", "late_reads"):
            object.__setattr__(self, name, value)
        else:
            setattr(self._port, name, value)


@dataclass
class ServedSource:
    tracker: Tracker
    kind: str  # "sim", "fob" or "igtl"
    birds: list[int]
    ert: bool
    measurement_rate_hz: float
    paced: PacedPort | None = None

    def start(self) -> None:
        """Call right before reading: a paced source's real time starts now."""
        if self.paced is not None:
            self.paced.restart()

    def read_time_s(self, t_read_s: float) -> float:
        """When the reading whose read returned at ``t_read_s`` (on the tracker's clock,
        :meth:`~arreg.tracking.readings.TrackerReadings.read_times_s`) was read, on ``time.monotonic``."""
        return self.paced.read_wall_s if self.paced is not None else t_read_s

    def health(self) -> dict:
        health = self.tracker.health()
        if self.paced is not None:
            health["late_reads"] = self.paced.late_reads
        return health

    def close(self) -> None:
        self.tracker.close()


def open_source(port: str, timeout_s: float | None = None, accept_in_sync: bool = True) -> ServedSource:
    """The tracker ``port`` names (:func:`arreg.tracking.tracker_port.open_tracker`), ready to serve.

    A Flock of Birds accepts a complete record at once while its stream is in sync
    (``accept_in_sync``, :class:`~arreg.tracking.fob.driver.FobConfig`), not after the idle
    line: 0.3 ms less latency per reading."""
    from arreg.tracking.igtl.url import is_igtl_url

    fob = {} if is_igtl_url(port) else {"accept_in_sync": accept_in_sync}
    tracker = open_tracker(port, timeout_s=timeout_s, **fob)
    try:
        birds = [int(b) for b in tracker.meta().get("birds", "0").split(",") if b != ""] or [0]
        if is_igtl_url(port):
            return ServedSource(tracker, "igtl", birds, False, FOB_RATE_HZ)
        ert = bool(tracker.config.ert)
        if port.startswith("sim://"):
            rate = float(tracker.port.emulator.measurement_rate_hz)
            paced = PacedPort(tracker.port)
            tracker.port = paced
            return ServedSource(tracker, "sim", birds, ert, rate, paced)
        return ServedSource(tracker, "fob", birds, ert, _flock_rate_hz(tracker))
    except BaseException:
        tracker.close()
        raise


def _flock_rate_hz(driver) -> float:
    from arreg.tracking.fob.driver import FobError

    try:
        return float(driver.info().units[0]["measurement_rate_hz"]) or FOB_RATE_HZ
    except (FobError, IndexError, KeyError):
        return FOB_RATE_HZ
