"""Any pose tracker arreg reads, behind one ``--port`` string: the device-neutral contract.

``--port`` names the device and how to reach it:

* a serial device, pty link or pyserial URL: a Flock of Birds (:mod:`arreg.tracking.fob`);
* ``sim://LAB?...``: the in-process FOB emulator (:mod:`arreg.tracking.fob.transport`);
* ``igtl://HOST:PORT/DEVICE[?units=m]``: one device's TRANSFORM/POSITION messages from an
  OpenIGTLink server such as PlusServer (:mod:`arreg.tracking.igtl`).

Whatever the device, a :class:`Tracker` yields :class:`~arreg.tracking.readings.TrackerReadings`
batches (metres, scalar-first quaternions, ``t_host_s`` on :attr:`Tracker.clock`; a device
that stamps its own readings also fills ``t_sender_s``), says what a tracker log's header
should record (:meth:`Tracker.meta`) and how the link behaved (:meth:`Tracker.health`).
A device failure it cannot recover from is a :class:`TrackerError` (one line).
"""
from __future__ import annotations

from typing import Callable, Iterator, Protocol

from arreg.tracking.readings import TrackerReadings


class TrackerError(RuntimeError):
    """A tracker failed in a way its driver could not recover from (one line, for the user)."""


class Tracker(Protocol):
    port: str  # the --port string it was opened from
    clock: Callable[[], float]  # the host clock of t_host_s (time.monotonic, or a sim port's own)

    def readings(self, count: int | None = None) -> Iterator[TrackerReadings]:
        """Batches as they arrive, ``count`` readings in all (None: until closed or interrupted)."""
        ...

    def meta(self) -> dict[str, str]:
        """``key: value`` pairs a tracker log records about this device (port, units, frames...)."""
        ...

    def health(self) -> dict:
        """How the link behaved: at least ``events`` (list of JSON dicts, e.g. a lost and
        reconnected server) and ``dropped`` (reason -> count of readings never passed on)."""
        ...

    def close(self) -> None:
        ...

    def __enter__(self) -> "Tracker":
        ...

    def __exit__(self, *exc) -> None:
        ...
