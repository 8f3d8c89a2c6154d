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
:func:`open_tracker` turns a ``--port`` string into the right one.

(:class:`~arreg.tracking.fob.driver.FobDriver` predates the contract: its ``port`` is the
open serial-like object that the collection code reaches the simulated clock through, and
its ``--port`` string is ``meta()["port"]``.)
"""
from __future__ import annotations

from typing import Callable, Iterator, Protocol

from arreg.tracking.readings import TrackerReadings
from arreg.tracking.tracker_error import TrackerError

__all__ = ["Tracker", "TrackerError", "open_tracker"]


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


def open_tracker(port: str, timeout_s: float | None = None, src: str | None = None, dst: str | None = None,
                 **fob_options) -> Tracker:
    """The tracker ``port`` names, connected and streaming-ready.

    * ``igtl://...``: an :class:`~arreg.tracking.igtl.client.IgtlTracker` (``timeout_s``: the
      connect and first-reading timeout; ``src``/``dst``: the readings' frames, default
      ``receiver``/``transmitter``);
    * anything else: a Flock of Birds, detected and initialised as ``arreg fob stream`` does
      (:func:`arreg.tracking.fob.detect.open_detected`; ``fob_options`` are its settings:
      ``birds``, ``ert``, ``hemisphere``, ``quaternion``...). Its readings are always
      ``receiver2transmitter`` and its waits are the driver's own (``timeout_s`` is not used).

    A bad ``port`` is an :class:`~arreg.calib.errors.InputError`; a device that does not
    answer, a :class:`TrackerError` (:class:`~arreg.tracking.fob.driver.FobError` is one).
    """
    from arreg.calib.errors import InputError
    from arreg.tracking.igtl.url import is_igtl_url

    if is_igtl_url(port):
        from arreg.tracking.igtl.client import IgtlTracker

        if fob_options:
            raise InputError(port, None, f"option(s) {', '.join(sorted(fob_options))} are for a Flock of Birds port")
        frames = {k: v for k, v in (("src", src), ("dst", dst)) if v is not None}
        return IgtlTracker(port, timeout_s=timeout_s, **frames)
    if (src, dst) not in ((None, None), ("receiver", "transmitter")):
        raise InputError(port, None, "a Flock of Birds reads receiver2transmitter only")
    from arreg.tracking.fob.detect import open_detected
    from arreg.tracking.fob.records import Format

    fob_options.setdefault("format", Format.POSITION_QUATERNION)
    try:
        return open_detected(port, **fob_options)
    except InputError:
        raise
    except ValueError as exc:  # a setting FobConfig refuses
        raise InputError(port, "options", str(exc)) from None
