"""One device's poses from an OpenIGTLink server (PlusServer, Slicer, ...), as a :class:`Tracker`.

``IgtlTracker("igtl://127.0.0.1:18944/ProbeToTracker")`` connects (retrying until its
timeout; nobody listening there is an :class:`~arreg.calib.errors.InputError`, like a device
that never sends: a wrong address or name, exit 2 on the command line) and starts a receiver
thread. The thread reads the socket, frames the bytes (:class:`~arreg.tracking.igtl.wire.MessageReader`:
garbage dropped and counted, the stream resyncs) and keeps the TRANSFORM and POSITION
messages of the URL's device; every other device and type is counted and ignored. Each
reading gets ``t_read_s = clock()`` taken when the recv that completed its message returned
(host monotonic seconds), ``t_sender_s``, the header's stamp (seconds since 1970 UTC; NaN when
the sender leaves it 0), and its own receive time ``t_host_s``: the last message of a recv at
the recv's time, an earlier one of the same recv back-dated by how much earlier the sender
stamped it (none without stamps), never before the previous recv, strictly increasing
(:mod:`arreg.tracking.receive_times`, as the FOB driver does). Translations are converted
from the URL's units (millimetres unless ``?units=m``) to metres; a rotation that is not one
(:func:`~arreg.tracking.igtl.bodies.rigid`), a NaN or an infinity is dropped and counted as
``not_rigid``; quaternions come from the matrix through :mod:`arreg.calib.rotations`.

:meth:`IgtlTracker.readings` yields what arrived since the previous batch, waiting on a
condition the receiver signals (no polling). Readings the caller did not take yet stay
queued, none is overwritten (unlike pyigtl's one-slot-per-device store).

A server that goes away (the connection closes or errors) is a ``server-lost``
:class:`~arreg.tracking.fob.driver.RecoveryEvent` in ``health()["events"]``: the thread
reconnects with backoff (50 ms doubling to 1 s) and readings resume; the event records the
last reading before, the first after and the failed attempts. After ``recover_timeout_s``
without the server, :meth:`readings` raises :class:`TrackerError` (a device failure: what was
read is kept). A device whose first reading does not come within ``timeout_s`` (default 5 s)
is an InputError naming the devices that did.
"""
from __future__ import annotations

import logging
import socket
import threading
import time
from typing import Callable, Iterator

import numpy as np

from arreg.calib import rotations as rot
from arreg.calib.errors import InputError
from arreg.tracking.fob.driver import RecoveryEvent
from arreg.tracking.igtl.bodies import position_content, rigid_mask, transforms_content, unit_quaternion
from arreg.tracking.igtl.url import parse_igtl_url
from arreg.tracking.igtl.wire import Message, MessageReader
from arreg.tracking.readings import TrackerReadings
from arreg.tracking.receive_times import ReceiveTimes
from arreg.tracking.tracker_error import TrackerError

log = logging.getLogger(__name__)

DEFAULT_TIMEOUT_S = 5.0
RECOVER_TIMEOUT_S = 30.0
RECV_BYTES = 1 << 16
RECV_POLL_S = 0.2  # how often a blocked recv looks at the stop flag (close() also shuts the socket)
POSE_TYPES = ("TRANSFORM", "POSITION")
OWN_DROPS = ("other_device", "other_type", "not_rigid", "no_orientation", "cut_off")


class IgtlTracker:
    """The poses of the device an ``igtl://HOST:PORT/DEVICE`` URL names (see the module doc).

    Parameters
    ----------
    url : ``igtl://HOST:PORT/DEVICE[?units=m|mm][&timeout=S]``.
    timeout_s : connect and first-reading timeout, seconds (default: the URL's, else 5 s).
    clock : host clock of ``t_host_s`` (default ``time.monotonic``, the video capture's clock).
    src, dst : the frames of the readings (``receiver2transmitter`` by default; an optical
        truth tracker's marker pose is ``marker``/``tracker``).
    recover_timeout_s : how long a lost server may take to come back.
    """

    def __init__(self, url: str, timeout_s: float | None = None, clock: Callable[[], float] = time.monotonic,
                 src: str = "receiver", dst: str = "transmitter", recover_timeout_s: float = RECOVER_TIMEOUT_S):
        self.url = parse_igtl_url(url)
        self.port = url
        self.clock = clock
        self.timeout_s = float(timeout_s if timeout_s is not None else self.url.timeout_s or DEFAULT_TIMEOUT_S)
        self.src, self.dst = src, dst
        self.recover_timeout_s = recover_timeout_s
        self.reader = MessageReader()
        self.events: list[RecoveryEvent] = []
        self.devices: dict[str, int] = {}  # device name -> good messages seen
        self.dropped = dict.fromkeys(OWN_DROPS, 0)
        self.received = 0  # readings accepted
        self.reconnections = 0
        self._cond = threading.Condition()
        self._pending: list[tuple] = []  # (t_host_s, t_sender_s, position_m (3,), quat_wxyz (4,), t_read_s)
        self._receive_times = ReceiveTimes()  # the receiver thread's
        self._open_events: list[RecoveryEvent] = []
        self._last_reading_t: float | None = None
        self._fatal: str | None = None
        self._stop = threading.Event()
        self._sock = self._connect(time.monotonic() + self.timeout_s)
        self._receive_times.not_before(clock())
        self._started_s = time.monotonic()
        self._thread = threading.Thread(target=self._run, name=f"igtl {self.url.address}", daemon=True)
        self._thread.start()

    # --- the Tracker contract ------------------------------------------------------------

    def readings(self, count: int | None = None) -> Iterator[TrackerReadings]:
        """Batches of what arrived since the previous one, ``count`` readings in all (None:
        until closed). Readings past ``count`` stay queued for the next call."""
        emitted = 0
        while count is None or emitted < count:
            batch = self._take(None if count is None else count - emitted)
            if batch is None:
                return
            emitted += len(batch)
            yield batch

    def meta(self) -> dict[str, str]:
        return {"port": self.port, "protocol": "openigtlink", "device": self.url.device,
                "sender_units": self.url.units, "birds": "0"}

    def health(self) -> dict:
        with self._cond:
            return {"messages": self.reader.messages, "readings": self.received, "devices": dict(self.devices),
                    "dropped": {**self.reader.dropped, **self.dropped}, "garbage_bytes": self.reader.garbage_bytes,
                    "reconnections": self.reconnections, "events": [e.to_json() for e in self.events]}

    def close(self) -> None:
        """Stop the receiver thread and close the socket (idempotent)."""
        self._stop.set()
        sock = self._sock
        try:
            sock.shutdown(socket.SHUT_RDWR)  # wakes a blocked recv now
        except OSError:
            pass
        self._thread.join(timeout=2.0)
        sock.close()
        with self._cond:
            self._cond.notify_all()

    def __enter__(self) -> "IgtlTracker":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # --- the caller's side ---------------------------------------------------------------

    def _take(self, limit: int | None) -> TrackerReadings | None:
        with self._cond:
            while not self._pending:
                if self._fatal is not None:
                    raise TrackerError(self._fatal)
                if self._stop.is_set():
                    return None
                if self.received:
                    self._cond.wait(1.0)  # bounded only so that Ctrl-C and close() are seen
                    continue
                remaining = self._started_s + self.timeout_s - time.monotonic()
                if remaining <= 0:
                    raise InputError(None, None, self._never_arrived())
                self._cond.wait(remaining)
            n = len(self._pending) if limit is None else min(limit, len(self._pending))
            rows, self._pending = self._pending[:n], self._pending[n:]
        t_host, t_sender, pos, quat, t_read = zip(*rows)
        return TrackerReadings(np.array(t_host), np.zeros(n, dtype=int), np.array(pos), np.array(quat),
                               t_sender_s=np.array(t_sender), src=self.src, dst=self.dst, t_read_s=np.array(t_read))

    def _never_arrived(self) -> str:
        device = self.url.device
        if self.devices.get(device):
            drops = ", ".join(f"{k} {v}" for k, v in self.dropped.items() if v and k != "other_device")
            return (f"{self.url}: device {device!r} sent {self.devices[device]} message(s) within "
                    f"{self.timeout_s:g} s, none a usable pose ({drops or 'no TRANSFORM or POSITION'})")
        seen = ", ".join(f"{name!r} ({n})" for name, n in sorted(self.devices.items())) or "none"
        return f"{self.url}: no message from device {device!r} within {self.timeout_s:g} s (devices that did arrive: {seen})"

    # --- the receiver thread -------------------------------------------------------------

    def _connect(self, deadline: float) -> socket.socket:
        delay = 0.05
        while True:
            try:
                sock = socket.create_connection((self.url.host, self.url.port),
                                                timeout=max(0.05, min(1.0, deadline - time.monotonic())))
                sock.settimeout(RECV_POLL_S)
                return sock
            except OSError as exc:
                if time.monotonic() + delay > deadline:
                    raise InputError(None, None, f"{self.url}: cannot connect to {self.url.address} within "
                                       f"{self.timeout_s:g} s ({_reason(exc)})") from None
                time.sleep(delay)
                delay = min(2 * delay, 0.5)

    def _run(self) -> None:
        sock = self._sock
        while not self._stop.is_set():
            try:
                data = sock.recv(RECV_BYTES)
                why = "the server closed the connection"
            except socket.timeout:
                continue
            except OSError as exc:
                data, why = b"", f"receive error: {_reason(exc)}"
            if not data:
                if self._stop.is_set():
                    return
                sock = self._reconnect(sock, why)
                if sock is None:
                    return
                continue
            t = self.clock()
            self._accept(self.reader.feed(data), t)

    def _accept(self, messages: list[Message], t: float) -> None:
        """Readings of this device's good pose messages, queued for :meth:`readings`."""
        rows = pose_rows(messages, t, self.url.device, self.url.m_per_unit, self.devices, self.dropped)
        stamps = self._receive_times.stamps(t, [0] * len(rows), _sent_before_last([r[1] for r in rows]))
        if not rows:
            return
        rows = [(t_host, *row[1:], t) for t_host, row in zip(stamps.tolist(), rows)]
        with self._cond:
            self._pending.extend(rows)
            self.received += len(rows)
            self._last_reading_t = t
            for event in self._open_events:
                event.first_record_t_s = t
            self._open_events.clear()
            self._cond.notify_all()

    def _reconnect(self, old: socket.socket, why: str) -> socket.socket | None:
        """A new connection to the server, retried with backoff; None when stopped or given up."""
        old.close()
        if self.reader.reset():
            self.dropped["cut_off"] += 1  # a message the lost connection cut in two
        event = RecoveryEvent("server-lost", self.clock(), f"{self.url.address}: {why}", self._last_reading_t)
        with self._cond:
            self.events.append(event)
            self._open_events.append(event)
        log.warning("OpenIGTLink %s: %s; reconnecting", self.url.address, why)
        deadline = time.monotonic() + self.recover_timeout_s
        delay = 0.05
        while not self._stop.is_set():
            try:
                sock = socket.create_connection((self.url.host, self.url.port), timeout=1.0)
                sock.settimeout(RECV_POLL_S)
            except OSError as exc:
                if time.monotonic() + delay > deadline:
                    with self._cond:
                        self._fatal = (f"{self.url}: the server at {self.url.address} went away ({why}) and was "
                                       f"not back within {self.recover_timeout_s:g} s ({_reason(exc)})")
                        self._cond.notify_all()
                    return None
                event.attempts += 1
                self._stop.wait(delay)
                delay = min(2 * delay, 1.0)
                continue
            self._sock = sock
            self._receive_times.not_before(self.clock())
            self.reconnections += 1
            event.detail += f"; reconnected after {event.attempts} failed attempt(s)"
            log.info("OpenIGTLink %s: reconnected", self.url.address)
            return sock
        return None


def pose_rows(messages: list[Message], t_host_s: float, device: str, m_per_unit: float,
              devices: dict[str, int], dropped: dict[str, int]) -> list[tuple]:
    """``(t_host_s, t_sender_s, position_m (3,), quat_wxyz (4,))`` of each usable pose message
    of ``device``; ``devices`` counts every message by device, ``dropped`` the rest by reason
    (keys :data:`OWN_DROPS`). The TRANSFORMs of a feed are decoded, checked and converted
together: scipy's ``Rotation.from_matrix`` costs ~110 us a call whatever the batch size
(benchmarks/RESULTS.md, OpenIGTLink), so a backlog is one call, not one per message."""
    rows: list = []
    transforms: list[tuple[int, Message]] = []  # (row index, message): decoded together below
    for m in messages:
        devices[m.device] = devices.get(m.device, 0) + 1
        if m.device != device:
            dropped["other_device"] += 1
        elif m.type == "TRANSFORM":
            transforms.append((len(rows), m))
            rows.append(None)
        elif m.type == "POSITION":
            p, q = position_content(m.content)
            if q is None:
                dropped["no_orientation"] += 1
            elif unit_quaternion(q, p):
                rows.append((t_host_s, m.t_sender_s, p * m_per_unit, rot.canonical(rot.normalize(q))))
            else:
                dropped["not_rigid"] += 1
        else:
            dropped["other_type"] += 1
    if transforms:
        r, p = transforms_content([m.content for _, m in transforms])
        keep = rigid_mask(r, p)
        dropped["not_rigid"] += int(np.count_nonzero(~keep))
        quats = iter(rot.quat_from_matrix(r[keep])) if keep.any() else iter(())
        for (i, m), ok, p_i in zip(transforms, keep.tolist(), p * m_per_unit):
            if ok:
                rows[i] = (t_host_s, m.t_sender_s, p_i, next(quats))
        rows = [row for row in rows if row is not None]
    return rows


def _sent_before_last(t_sender_s: list[float]) -> list[float]:
    """Seconds each message of one recv was stamped before the recv's last stamped one (0
    without stamps: NaN): how much earlier it arrived, if the sender sends as it stamps."""
    last = next((t for t in reversed(t_sender_s) if t == t), None)
    if last is None:
        return [0.0] * len(t_sender_s)
    return [max(0.0, last - t) if t == t else 0.0 for t in t_sender_s]


def _reason(exc: BaseException) -> str:
    if isinstance(exc, ConnectionRefusedError):
        return "connection refused: nobody listening"
    if isinstance(exc, (socket.timeout, TimeoutError)):
        return "timed out"
    text = (getattr(exc, "strerror", None) or str(exc)).strip().splitlines()
    return text[0] if text else type(exc).__name__
