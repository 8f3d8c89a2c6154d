"""The service: a tracker's readings corrected one by one and served as they arrive.

:func:`serve` opens everything (model, receiver-serial check, source, OpenIGTLink server,
the Flock of Birds proxy), then a reader thread takes the source's batches and, for **each
reading** as soon as its batch is read (one ``correct_one`` per reading: no batching delay):

1. corrects it, unless its position lies outside the model's support (``inside_one``): such
   a reading is served **as read** under ``NAME`` too and counted (``outside``), because a
   correction is only known where the model was calibrated (the pipeline marks such frames
   ``outside_table`` for the same reason) and an extrapolated polynomial can be worse than
   none; ``outside="correct"`` serves the model's extrapolation instead;
2. sends ``NAME`` (corrected) then ``NAMERaw`` (as read), TRANSFORMs in millimetres stamped
   with the reading's acquisition time (:mod:`.stamps`), to every OpenIGTLink client
   (:class:`~arreg.tracking.igtl.server.IgtlServer`: never blocks, a slow client's queue
   drops and counts); the readings of one read (a flock's birds) go in one write per client;
3. publishes the corrected pose to the proxy (``fob_link``), which answers the FOB host;
4. records the added latency of each output: the reading's bytes read -> its OpenIGTLink
   messages written (:mod:`.latency`; :mod:`.source` for a ``sim://`` source, paced to real
   time), and -> its FOB record written to the pty (the proxy's own ``latency_ms``: its serving
   thread encodes and writes the record once woken). The OpenIGTLink figure is taken before the
   proxy is woken, so it does not include the proxy thread's turn with the GIL.

The caller's thread waits for the duration, its ``stop`` event, a source that failed for
good, or Ctrl-C / SIGTERM (KeyboardInterrupt), then closes the clients, removes the pty and
returns a :class:`ServeSummary`; a :class:`.status.StatusTicker` reports every second meanwhile.
"""
from __future__ import annotations

import contextlib
import gc
import os
import sys
import threading
import time
from dataclasses import dataclass, field
from typing import Callable

from arreg.app.serve.checks import check_receiver_serial, source_receiver_serial
from arreg.app.serve.latency import LatencyRecord
from arreg.app.serve.messages import pose_message
from arreg.app.serve.names import device_names
from arreg.app.serve.source import open_source
from arreg.app.serve.stamps import WallClock
from arreg.app.serve.status import Status, StatusTicker, source_status
from arreg.calib.errors import InputError

OUTSIDE_POLICIES = ("raw", "correct")
# The reader hands the GIL over whenever it wakes the server's or the proxy's thread (their
# wake-up writes release it); with Python's default 5 ms switch interval a woken thread can
# keep the reader waiting that long. 0.2 ms bounds the wait (benchmarks/RESULTS.md, arreg serve).
SWITCH_INTERVAL_S = 0.0002


@dataclass(frozen=True)
class ServeOptions:
    """What ``arreg serve`` was asked (see :mod:`arreg.app.commands.serve`)."""

    port: str
    model: str
    igtl_host: str = "127.0.0.1"
    igtl_port: int = 18944
    fob_link: str | None = None
    name: str | None = None
    force: bool = False
    receiver_serial: str | None = None
    duration_s: float | None = None
    outside: str = "raw"
    timeout_s: float | None = None  # an igtl:// source's connect and first-reading timeout
    status_period_s: float = 1.0
    latency_window_s: float = 10.0
    igtl_queue_messages: int = 256
    wait_idle: bool = False  # a Flock's records confirmed by the idle line (not accepted in sync)


@dataclass
class ServeSummary:
    """What a serving session did; ``error`` is set when the source failed for good."""

    port: str
    model: str
    method: str
    igtl_address: str
    names: dict
    duration_s: float
    readings: int
    outside: int
    rate_hz: float
    latency_ms: dict
    in_service_latency_ms: dict  # the part of it after the source's driver returned the batch
    igtl: dict
    proxy: dict | None
    source: dict
    receiver_serial: dict
    stopped_by: str
    error: str | None = None
    notes: list = field(default_factory=list)

    def to_json(self) -> dict:
        return dict(vars(self))

    def line(self) -> str:
        lat = self.latency_ms
        latency = "no latency sample" if lat.get("p50_ms") is None else \
            f"added latency p50 {lat['p50_ms']:.2f} ms, p99 {lat['p99_ms']:.2f} ms, max {lat['max_ms']:.2f} ms"
        proxy = "" if self.proxy is None else f", proxy {self.proxy.get('published', 0)} poses published"
        pty = {} if self.proxy is None else self.proxy.get("latency_ms", {})
        if pty.get("p50") is not None:
            proxy += f" (read -> FOB record written p50 {pty['p50']:.2f} ms, p99 {pty['p99']:.2f} ms)"
        return (f"arreg serve: served {self.readings} readings in {self.duration_s:.1f} s ({self.rate_hz:.1f}/s; "
                f"{self.outside} outside the model) to {self.igtl.get('connections', 0)} OpenIGTLink connection(s), "
                f"{self.igtl.get('dropped', 0)} messages dropped{proxy}; OpenIGTLink {latency}; "
                f"{self.source.get('events', 0)} source event(s); stopped by {self.stopped_by}")


class Service:
    """Everything open and ready (:func:`serve` runs it); ``close()`` is idempotent."""

    def __init__(self, options: ServeOptions, note: Callable[[str], None] = lambda line: None):
        from arreg.calib.correction.model_file import load_model
        from arreg.tracking.igtl.server import IgtlServer

        if options.outside not in OUTSIDE_POLICIES:
            raise InputError(None, "--outside", f"must be one of {', '.join(OUTSIDE_POLICIES)}")
        self.options = options
        self.notes: list[str] = []
        self._note = note
        self.model = load_model(options.model)
        self.serial = check_receiver_serial(options.model, self.model.metadata,
                                            source_receiver_serial(options.port, options.receiver_serial),
                                            options.force)
        if self.serial.note:
            self.note(self.serial.note)
        self._closing = contextlib.ExitStack()
        self.proxy = None
        try:
            self.source = open_source(options.port, options.timeout_s, accept_in_sync=not options.wait_idle)
            self._closing.callback(self.source.close)
            self.names = device_names(options.name, self.source.birds)
            self.server = IgtlServer(host=options.igtl_host, port=options.igtl_port,
                                     queue_messages=options.igtl_queue_messages)
            self._closing.callback(self.server.close)
            if not self.server.loopback:
                self.note(f"OpenIGTLink listens on {self.server.address}, reachable from other computers: "
                          f"it has no authentication and no encryption")
            if options.fob_link is not None:
                from arreg.tracking.fob.proxy import FobProxy

                self.proxy = FobProxy(options.fob_link, self.source.birds, self.source.ert,
                                      self.source.measurement_rate_hz, replace_stale=True).start()
                self._closing.callback(self.proxy.close)
        except BaseException:
            self._closing.close()
            raise
        self.clock = WallClock(self.source.tracker.clock)
        self.latency = LatencyRecord(options.latency_window_s)
        self.in_service = LatencyRecord(options.latency_window_s)  # the part after the source's driver
        self.served = 0
        self.outside = 0
        self.error: BaseException | None = None
        self.t0_s = time.monotonic()
        self._stop = threading.Event()
        self._done = threading.Event()
        self._last = (self.t0_s, 0)
        self._reader = threading.Thread(target=self._read_loop, name="serve reader", daemon=True)

    def note(self, line: str) -> None:
        self.notes.append(line)
        self._note(line)

    # --- the reader thread ---------------------------------------------------------------

    def _read_loop(self) -> None:
        try:
            self.source.start()
            for batch in self.source.tracker.readings():
                self._serve_batch(batch)
                if self._stop.is_set():
                    break
        except BaseException as exc:  # noqa: BLE001 - handed to the caller's thread
            if not self._stop.is_set():
                self.error = exc
        finally:
            self._done.set()

    def _serve_batch(self, batch) -> None:
        """Correct each reading of one read of the source and serve them: every message of the
        read in one write per client (one system call and one wake-up of each client per read,
        not per message), then each corrected pose to the FOB proxy."""
        t_batch = time.monotonic()  # the driver handed the batch over: what follows is the service's
        model, names, source = self.model, self.names, self.source
        correct_outside = self.options.outside == "correct"
        t_host = batch.t_host_s.tolist()  # each reading's receive time: its message's stamp
        t_read = batch.read_times_s().tolist()  # when its bytes were read: the added latency's start
        t_sender = batch.t_sender_s.tolist() if batch.t_sender_s is not None else [None] * len(t_host)
        messages, corrected = [], []
        for i, bird in enumerate(batch.bird.tolist()):
            p, q = batch.position_m[i], batch.quat_wxyz[i]
            if model.inside_one(p):
                pc, qc = model.correct_one(p, q)
            else:
                self.outside += 1
                pc, qc = model.correct_one(p, q) if correct_outside else (p, q)
            device = names[bird]
            stamp = self.clock.stamp(t_host[i], t_sender[i])
            messages += (pose_message(device.corrected, pc, qc, stamp), pose_message(device.raw, p, q, stamp))
            corrected.append((bird, pc, qc, source.read_time_s(t_read[i])))
        self.server.send_all(messages)
        written = time.monotonic()  # the OpenIGTLink messages are written (or queued for a slow client)
        for *_, t_read in corrected:
            self.latency.add(written, written - t_read)
            self.in_service.add(written, written - t_batch)
        if self.proxy is not None:  # its own latency, read -> FOB record written: FobProxy.stats()
            for bird, pc, qc, t_read in corrected:
                self.proxy.publish(bird, pc, qc, t_read, latency_from_s=t_read)
        self.served += len(corrected)

    # --- status and the end --------------------------------------------------------------

    def status(self) -> Status:
        now = time.monotonic()
        served = self.served
        t_last, served_last = self._last
        self._last = (now, served)
        rate = (served - served_last) / (now - t_last) if now > t_last else 0.0
        return Status(t_s=round(now - self.t0_s, 3), readings_per_s=round(rate, 1), readings=served,
                      outside=self.outside, latency_ms=self.latency.recent(now), igtl=self.server.stats(),
                      proxy=None if self.proxy is None else self.proxy.stats(),
                      source=source_status(self.source.health(), served))

    def run(self, on_status: Callable[[Status], None] | None = None,
            stop: threading.Event | None = None) -> ServeSummary:
        """Serve until the duration passes, ``stop`` is set, the source fails or Ctrl-C."""
        options = self.options
        ticker = StatusTicker(self.status, on_status, options.status_period_s) if on_status else None
        self.t0_s = time.monotonic()
        self._last = (self.t0_s, 0)
        deadline = None if options.duration_s is None else self.t0_s + options.duration_s
        stopped_by = "the source ending"
        # what was allocated until now (numpy, scipy, the model) is never garbage: keep the
        # collector from walking it while readings wait (p99 of the added latency)
        gc.collect()
        gc.freeze()
        switch_s = sys.getswitchinterval()
        sys.setswitchinterval(SWITCH_INTERVAL_S)
        self._reader.start()
        if ticker:
            ticker.start()
        try:
            while not self._done.is_set():
                if stop is not None and stop.is_set():
                    stopped_by = "request"
                    break
                if deadline is not None and time.monotonic() >= deadline:
                    stopped_by = "duration"
                    break
                wait = 0.1 if deadline is None else max(0.0, min(0.1, deadline - time.monotonic()))
                self._done.wait(wait)
        except KeyboardInterrupt:
            stopped_by = "interrupt"
        finally:
            t_end = time.monotonic()
            self._stop.set()
            self._reader.join(timeout=0.5)
            if ticker:
                ticker.stop()
            self._drain()
            self.close()  # also wakes a reader blocked on a silent source
            self._reader.join(timeout=2.0)
            sys.setswitchinterval(switch_s)
        if self.error is not None:
            if isinstance(self.error, InputError):
                raise self.error
            stopped_by = "a source failure"
        return self._summary(t_end - self.t0_s, stopped_by)

    def close(self) -> None:
        self._closing.close()

    def __enter__(self) -> "Service":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _drain(self, quiet_s: float = 0.05, bound_s: float = 0.5) -> None:
        """Let the server write what its clients' queues still hold (until nothing moves for
        ``quiet_s``, at most ``bound_s``), so a stop does not cut the last readings off."""
        deadline = time.monotonic() + bound_s
        sent = self.server.stats()["sent"]
        while time.monotonic() < deadline:
            time.sleep(quiet_s)
            now = self.server.stats()["sent"]
            if now == sent:
                return
            sent = now

    def _summary(self, duration_s: float, stopped_by: str) -> ServeSummary:
        o = self.options
        return ServeSummary(
            port=o.port, model=os.fspath(o.model), method=self.model.method, igtl_address=self.server.address,
            names={str(b): [n.corrected, n.raw] for b, n in self.names.items()}, duration_s=round(duration_s, 3),
            readings=self.served, outside=self.outside,
            rate_hz=round(self.served / duration_s, 2) if duration_s > 0 else 0.0,
            latency_ms=self.latency.overall(), in_service_latency_ms=self.in_service.overall(), igtl=self.server.stats(),
            proxy=None if self.proxy is None else self.proxy.stats(),
            source=source_status(self.source.health(), self.served), receiver_serial=self.serial.to_json(),
            stopped_by=stopped_by, error=None if self.error is None else _one_line(self.error), notes=self.notes)


def serve(options: ServeOptions, on_status: Callable[[Status], None] | None = None,
          note: Callable[[str], None] = lambda line: None, stop: threading.Event | None = None) -> ServeSummary:
    """Open, serve, close (see the module doc). A bad model, port, name or address, the
    OpenIGTLink port in use, the link path taken or a refused receiver serial is an
    :class:`InputError` before anything is served; a source that fails for good ends the
    session with ``error`` set in the summary."""
    service = Service(options, note)
    try:
        return service.run(on_status, stop)
    finally:
        service.close()


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0]}" if text and not isinstance(exc, RuntimeError) else \
        (text[0] if text else type(exc).__name__)
