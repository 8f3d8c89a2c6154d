"""A Flock of Birds on a pseudo-terminal whose records carry CORRECTED poses of a real tracker.

``arreg serve --fob-link PATH`` reads a real tracker, corrects every reading and calls
:meth:`FobProxy.publish`; a FOB program (VRPN's ``vrpn_Tracker_Flock``, arreg's own
:class:`~arreg.tracking.fob.driver.FobDriver`, any legacy host) opens ``PATH`` as it would open
``/dev/ttyUSB0`` and reads corrected poses unmodified::

    with FobProxy("/tmp/fob-corrected", birds=[2, 3], ert=True, measurement_rate_hz=103.3) as proxy:
        for reading in corrected_readings():
            proxy.publish(reading.bird, reading.position_m, reading.quat_wxyz, reading.t_s)

What the proxy answers itself, and what it passes to the real device
--------------------------------------------------------------------
It answers **every** command itself, from its own emulated state (the
:class:`~arreg.tracking.fob.emulator.FobEmulator` that ``arreg emulate fob`` serves): POINT,
STREAM and STREAM STOP, RUN/SLEEP, AUTO-CONFIG and the flock status, EXAMINE and CHANGE VALUE,
group mode, RS232 TO FBB, the record formats, HEMISPHERE, report rate, button and metal bytes,
ANGLE ALIGN / REFERENCE FRAME / OFFSET / BORESIGHT. **Nothing the host sends reaches the real
device**: arreg's driver owns the real device's configuration (its format, hemisphere, group
mode and rate were chosen for the correction model), and a second host changing them under it
would corrupt the readings being corrected. The proxy presents the real device's hardware
(``birds`` at the same FBB addresses, the ERC and the ERT's fixed 144 in scale if there is one),
so a host's start-up sequence finds what it expects. A host that asks for a format or a
hemisphere gets records in that format and hemisphere, computed from the corrected
``receiver2transmitter`` pose (a host choosing the other hemisphere sees the position mirrored
through the transmitter, as the real device would report it). The measurement rate a host
reads (EXAMINE 6/7) is the real device's; a rate the host sets is stored and reported, but
records follow the real readings (the proxy cannot measure faster than the device). SLEEP stops
the proxy's output, never the real device.

Before the first corrected pose of a bird, POINT for it gets no record and a stream sends
nothing (a host never reads a pose that was not measured), without an error code: a host's
start-up sequence (which sends POINT to stop a stream, then checks the error code) still
succeeds, and its stream starts when the readings do. BORESIGHT then sets error 17 ("No FBB
Data"): there is no orientation to zero. After the first pose, POINT answers the latest one.

Streaming: one record per published reading
--------------------------------------------
In STREAM mode a record (group mode: one per running bird) goes out as soon as a reading has
been published for every streamed bird, each reading exactly once, instead of on the
emulator's own measurement grid. The grid would resample the latest pose at a clock that
drifts against the real device's, adding up to one measurement period of delay (uniform,
~5 ms on average at 103 Hz) and repeating or skipping readings where the clocks slip; driven
by :meth:`FobProxy.publish` the added delay is the wake-up of the serving thread and the
encoding (~0.1-0.2 ms per record). Measured on 2 shared cores, one bird published at 100 Hz for
10 s, a raw host in another process (publish -> host read; in brackets publish -> record
written, what :meth:`FobProxy.stats` reports):

* publish-driven (this module): p50 0.7-0.9 ms, p99 1.6-2.4 ms (p50 0.44-0.51 ms, p99
  0.9-1.8 ms; four runs); 1000 records for 1000 readings, none repeated or skipped;
* on the grid (``FobEmulator`` + :class:`~arreg.tracking.fob.pose_sources.LatestPoseSource`,
  103.3 Hz): p50 5.4 ms, p99 10 ms; 1240 records, 243 repeats and 4-5 readings skipped.

Each record carries its own reading's pose, also when the serving thread is woken late and
finds several readings (readings are queued with their poses, not just the latest). If a bird
of a group stays silent (its reading dropped by the real link) the others still go out, one
measurement period after their reading or when their next reading arrives, with that bird's
latest pose. REPORT RATE keeps every n-th reading.

Link path: the pseudo-terminal and the symlink are made at once. A path that exists and is not
a stale link of a dead proxy or emulator (a regular file, a directory, a link to something
other than a pseudo-terminal, a live pseudo-terminal someone holds) is an
:class:`~arreg.calib.errors.InputError`. A stale link (its pseudo-terminal gone, e.g. a killed
service; or its number reused by an interactive terminal, which is in canonical mode, while
arreg's are raw) is replaced, and :meth:`FobProxy.stats` says so.
"""
from __future__ import annotations

import ctypes
import logging
import math
import os
import stat
import struct
import termios
import threading
import time
from collections import Counter, deque
from pathlib import Path
from typing import Sequence

import numpy as np

from arreg.calib.errors import InputError
from arreg.tracking.fob.emulator import FobEmulator
from arreg.tracking.fob.pose_sources import LatestPoseSource
from arreg.tracking.fob.pty_link import PtyLink
from arreg.tracking.fob.units import EmulatorConfig

log = logging.getLogger(__name__)

NO_FBB_DATA = 17  # the device's error code for a measurement it does not have
LATENCY_WINDOW = 4096  # publish -> write delays kept for stats()


def emulator_config(birds: Sequence[int], ert: bool, addressing: str = "normal") -> EmulatorConfig:
    """The emulated hardware matching a real device whose sensors sit at FBB addresses ``birds``.

    ``[0]``: a standalone unit; ``[1..n]``: a flock without ERT; ``[2..n+1]`` with ``ert``: the ERC
    at address 1 and the birds behind it.
    """
    addresses = sorted({int(b) for b in birds})
    if addresses == [0]:
        if ert:
            raise InputError(None, "birds", "a standalone unit (address 0) has no ERT; an ERT flock starts at 2")
        return EmulatorConfig(birds=1, ert=False, standalone=True, addressing=addressing)
    first = 1 + int(ert)
    expected = list(range(first, first + len(addresses)))
    if not addresses or addresses != expected:
        raise InputError(None, "birds", f"FBB addresses {addresses} are not a flock "
                         f"({'[2, 3, ...] behind an ERC' if ert else '[0] standalone or [1, 2, ...]'})")
    try:
        return EmulatorConfig(birds=len(addresses), ert=ert, standalone=False, addressing=addressing)
    except ValueError as exc:
        raise InputError(None, "birds", str(exc)) from None


def check_link_path(link_path: str | os.PathLike) -> bool:
    """Whether ``link_path`` is a stale pseudo-terminal link to replace (False: it does not exist).

    Raises :class:`InputError` for anything else that is there.
    """
    path = Path(link_path)
    if not path.is_symlink():
        if not os.path.lexists(path):
            return False
        kind = "a directory" if path.is_dir() else "a regular file" if path.is_file() else "not a link"
        raise InputError(path, None, f"the link path exists and is {kind}; remove it or choose another path")
    target = os.readlink(path)
    if not target.startswith("/dev/pts/"):
        raise InputError(path, None, f"the link path is a link to {target}, not to a pseudo-terminal; "
                         "remove it or choose another path")
    try:
        mode = os.stat(target).st_mode
    except FileNotFoundError:
        return True  # its pseudo-terminal is gone: the process that made it is dead
    if stat.S_ISCHR(mode) and _canonical_terminal(target):
        return True  # the number was reused by an interactive terminal: the link is ours and stale
    raise InputError(path, None, f"the link path points to {target}, a live pseudo-terminal "
                     "(another arreg serve or emulate?); stop it or choose another path")


def _canonical_terminal(tty_path: str) -> bool:
    """Whether the terminal is in canonical (line) mode: a shell's, not a raw device link's."""
    try:
        fd = os.open(tty_path, os.O_RDONLY | os.O_NOCTTY | os.O_NONBLOCK)
    except OSError:
        return False  # not ours to open: treat as held
    try:
        return bool(termios.tcgetattr(fd)[3] & termios.ICANON)
    except termios.error:
        return False
    finally:
        os.close(fd)


class _OpenWatch:
    """Counts opens minus closes of a device file by other file descriptions (Linux inotify).

    The pty server keeps its own slave descriptor open (opened before the watch), so the count
    is the number of hosts holding the port. ``count()`` is None where inotify is unavailable.
    """

    IN_CLOSE_WRITE, IN_CLOSE_NOWRITE, IN_OPEN = 0x08, 0x10, 0x20
    EVENT = struct.Struct("iIII")  # wd, mask, cookie, name length

    def __init__(self, device_path: str):
        self.fd = -1
        self.opened = 0
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            fd = libc.inotify_init1(os.O_NONBLOCK | os.O_CLOEXEC)
            mask = self.IN_OPEN | self.IN_CLOSE_WRITE | self.IN_CLOSE_NOWRITE
            if fd >= 0 and libc.inotify_add_watch(fd, os.fsencode(device_path), mask) >= 0:
                self.fd = fd
            elif fd >= 0:
                os.close(fd)
        except (OSError, AttributeError):  # not Linux
            pass

    def count(self) -> int | None:
        if self.fd < 0:
            return None
        while True:
            try:
                data = os.read(self.fd, 4096)
            except (BlockingIOError, OSError):
                break
            i = 0
            while i + self.EVENT.size <= len(data):
                _, mask, _, name_len = self.EVENT.unpack_from(data, i)
                self.opened += bool(mask & self.IN_OPEN) - bool(mask & (self.IN_CLOSE_WRITE | self.IN_CLOSE_NOWRITE))
                i += self.EVENT.size + name_len
        return max(self.opened, 0)

    def close(self) -> None:
        if self.fd >= 0:
            os.close(self.fd)
            self.fd = -1


class ProxyEmulator(FobEmulator):
    """The emulator with its stream driven by published readings instead of its clock grid.

    Published readings arrive as ``(bird, position_m, quat_wxyz, host monotonic time of publish)``
    in :attr:`published` (appended by any thread); the serving thread drains them in
    :meth:`advance`, and each stream record carries its own reading's pose (even when the serving
    thread drains several readings at once, late).
    """

    def __init__(self, source: LatestPoseSource, config: EmulatorConfig):
        self.published: deque[tuple[int, np.ndarray, np.ndarray, float]] = deque(maxlen=1024)
        self.records_out = 0
        self.commands: Counter[str] = Counter()
        self.invalid_bytes = 0
        self.latencies_s: deque[float] = deque(maxlen=LATENCY_WINDOW)
        self.lock = threading.Lock()  # counters and latencies, read by stats() on another thread
        self._stamps: list[float] = []  # publish times of stream records queued, not yet written
        self._fresh: dict[int, tuple] = {}  # streamed birds with a reading not sent yet: (p, q, publish time)
        self._emitting: dict[int, tuple] | None = None  # the poses of the record set being encoded
        self._fresh_since = 0.0  # device time the first of them arrived
        self._measurements = 0
        super().__init__(source, config)

    # --- host -> device ----------------------------------------------------------------

    def _execute(self, name: str, byte: int, data: bytes, target: int | None, t_s: float) -> None:
        with self.lock:
            self.commands[name] += 1
        if name == "STREAM":
            self._fresh.clear()
        if name == "BORESIGHT" and not self.source.has(self._output_birds(target)):
            self.error_code = NO_FBB_DATA  # no measured orientation to zero
            return
        super()._execute(name, byte, data, target, t_s)

    def _skip(self, n: int) -> bool:
        with self.lock:
            self.invalid_bytes += n
        return super()._skip(n)

    # --- device -> host ----------------------------------------------------------------

    def _output_birds(self, target: int | None) -> list[int]:
        """The birds a POINT/STREAM addressed to ``target`` reports (as the emulator's records)."""
        address = self.master if target is None else target
        return self._sensors() if self.group and address == self.master else [address]

    def _records(self, target: int | None, t_meas: float, tick: int | None = None) -> bytes:
        birds = self._output_birds(target)
        measuring = bool(birds) and all(b in self.units and self.units[b].has_sensor and self.running(b) for b in birds)
        if measuring and not self.source.has(birds):
            return b""  # no reading yet: silent (see the module doc)
        out = super()._records(target, t_meas, tick)
        if out:
            with self.lock:
                self.records_out += len(birds)
        return out

    def advance(self, t_s: float) -> None:
        """Send one record set per published reading of the streamed birds (see the module doc)."""
        for code in self.faults.due_errors(t_s):
            self.error_code = code
        events = []
        while self.published:
            events.append(self.published.popleft())
        if self.streaming is None:
            self._fresh.clear()
            return
        target = None if self.streaming == self.master else self.streaming
        birds = self._output_birds(target)
        for bird, p, q, t_pub in events:
            if bird not in birds:
                continue
            if bird in self._fresh:  # its next reading came first: send what this set has
                self._emit(target, t_s)
            if not self._fresh:
                self._fresh_since = t_s
            self._fresh[bird] = (p, q, t_pub)
            if len(self._fresh) == len(birds):
                self._emit(target, t_s)
        if self._fresh and t_s >= self._fresh_since + self._period_s:
            self._emit(target, t_s)  # a bird stayed silent: send the others with its latest pose
        if self.streaming is not None and not self._running_any():
            self.streaming = None

    @property
    def _period_s(self) -> float:
        return 1.0 / self.source.measurement_rate_hz

    def _emit(self, target: int | None, t_s: float) -> None:
        fresh, self._fresh = self._fresh, {}
        self._measurements += 1
        if self._measurements % self.report_every:
            return
        stamp = max(t for _, _, t in fresh.values())
        self._emitting = {b: (p, q) for b, (p, q, _) in fresh.items()}
        try:
            data = self._records(target, t_s)
        finally:
            self._emitting = None
        if data and not self.xoff:
            self._send(data, t_s)
            self._stamps.append(stamp)

    def _poses(self, t_meas: float, birds: list[int], tick: int | None):
        """A stream record set's own readings; a silent bird's (and POINT's) latest pose."""
        if self._emitting is None:
            return super()._poses(t_meas, birds, tick)
        return [self._emitting[b] if b in self._emitting else self.source.poses_at(t_meas, [b])[0]
                for b in birds]

    def next_output_time(self) -> float | None:
        times = [self._out[0][0]] if self._out else []
        if self.streaming is not None and self._fresh:
            times.append(self._fresh_since + self._period_s)
        return min(times) if times else None

    def written(self, t_host_s: float) -> None:
        """The serving thread wrote everything queued: the stream records' publish -> write delays."""
        if self._stamps:
            with self.lock:
                self.latencies_s.extend(t_host_s - s for s in self._stamps)
            self._stamps.clear()


class _ProxyLink(PtyLink):
    """A :class:`PtyLink` that tells its emulator when output has been written."""

    def _write(self, data: bytes) -> None:
        super()._write(data)
        self.emulator.written(time.monotonic())


class FobProxy:
    """A FOB on a pty serving the latest corrected pose of each bird (see the module doc).

    link_path : where the symlink to the pseudo-terminal goes (the port a host opens).
    birds : FBB addresses of the real device's sensors: ``[0]`` standalone, ``[1]``, ``[1, 2]``,
        or ``[2, 3]`` behind an ERC.
    ert : the real device has an Extended Range Transmitter (the ERC at 1, 144 in full scale).
    measurement_rate_hz : the real device's rate (what EXAMINE 6/7 report).
    replace_stale : replace a stale link at ``link_path`` (False: refuse it like any other file).
    addressing : FBB addressing mode presented (normal unless the flock needs more).
    """

    def __init__(self, link_path: str | os.PathLike, birds: list[int], ert: bool, measurement_rate_hz: float,
                 replace_stale: bool = True, addressing: str = "normal"):
        config = emulator_config(birds, ert, addressing)
        if not measurement_rate_hz > 0:
            raise InputError(None, "measurement_rate_hz", f"must be > 0, got {measurement_rate_hz}")
        self.link_path = Path(link_path)
        stale = check_link_path(self.link_path)
        if stale and not replace_stale:
            raise InputError(self.link_path, None, "a stale link from an earlier run is there; remove it")
        self.replaced_stale = stale
        self.source = LatestPoseSource(measurement_rate_hz)
        self.emulator = ProxyEmulator(self.source, config)
        self._wake_r, self._wake_w = os.pipe()
        for fd in (self._wake_r, self._wake_w):
            os.set_blocking(fd, False)
        try:
            self.link = _ProxyLink(self.emulator, self.link_path)
        except OSError as exc:
            self._close_pipe()
            raise InputError(self.link_path, None, f"cannot create the link ({exc.strerror or exc})") from None
        if stale:
            log.info("replaced the stale link %s", self.link_path)
        self.link.wake_fd = self._wake_r
        self._watch = _OpenWatch(self.link.slave_name)
        self._watch_lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._serve, name=f"fob-proxy {self.link_path}", daemon=True)
        self.published = 0
        self.rejected = 0  # publications with a non-finite pose
        self.error: str | None = None  # why serving stopped, if it failed
        self._closed = False

    @property
    def slave_name(self) -> str:
        """The pseudo-terminal the link points to (``/dev/pts/N``)."""
        return self.link.slave_name

    def publish(self, bird: int, position_m, quat_wxyz, t_s: float, latency_from_s: float | None = None) -> None:
        """The latest CORRECTED ``receiver2transmitter`` pose of ``bird`` (metres, scalar-first) at
        host time ``t_s``. Never blocks: stores the pose and wakes the serving thread. Ignored
        after :meth:`close`; a pose with a NaN or infinity is not sent (counted in ``rejected``).
        The latency :meth:`stats` reports runs from ``latency_from_s`` (``time.monotonic``; e.g.
        when the reading's bytes were read, as ``arreg serve`` passes) to its record written;
        None: from this call."""
        if self._closed:
            return
        position_m, quat_wxyz = _floats(position_m), _floats(quat_wxyz)  # one reading: plain Python
        if not all(map(math.isfinite, position_m + quat_wxyz)):
            self.rejected += 1  # 14-bit words cannot say "no value": the reading is left out
            return
        self.source.publish(bird, position_m, quat_wxyz, t_s)
        p, q, _ = self.source.latest(int(bird))  # the copies stored (only this thread writes them)
        self.emulator.published.append((int(bird), p, q, time.monotonic() if latency_from_s is None else latency_from_s))
        self.published += 1
        self._wake()

    def _wake(self) -> None:
        try:
            os.write(self._wake_w, b"\0")
        except (BlockingIOError, OSError):  # full: the serving thread is awake already; closed: stopping
            pass

    def start(self) -> "FobProxy":
        """Serve the pty on a daemon thread (again: no effect)."""
        if self._thread.ident is None and not self._closed:
            self._thread.start()
        return self

    def _serve(self) -> None:
        try:
            self.link.serve(self._stop)
        except Exception as exc:  # the service reports it in its status line
            self.error = f"{type(exc).__name__}: {exc}"
            log.error("FOB proxy on %s stopped: %s", self.link_path, self.error)

    def stats(self) -> dict:
        """Counters since start; ``latency_ms``: publish (or its ``latency_from_s``) -> stream record written (milliseconds, over
        the last :data:`LATENCY_WINDOW` records); ``hosts``: programs holding the link open (None
        where inotify is missing, then ``host_connected`` is False)."""
        emu = self.emulator
        with emu.lock:
            commands = dict(emu.commands)
            records_out = emu.records_out
            invalid = emu.invalid_bytes
            latencies = np.array(emu.latencies_s)
        with self._watch_lock:  # stats() may be called from several threads
            hosts = self._watch.count()
        latency = {"n": int(latencies.size)}
        if latencies.size:
            p50, p99 = np.percentile(latencies, [50, 99]) * 1e3
            latency.update(p50=round(float(p50), 4), p99=round(float(p99), 4))
        return {"bytes_in": self.link.bytes_in, "bytes_out": self.link.bytes_out,
                "bytes_dropped": self.link.bytes_dropped, "records_out": records_out, "commands": commands,
                "invalid_bytes": invalid, "host_connected": bool(hosts), "hosts": hosts,
                "replaced_stale": self.replaced_stale, "published": self.published, "rejected": self.rejected,
                "streaming": emu.streaming is not None, "latency_ms": latency,
                "serving": self._thread.is_alive(), "error": self.error}

    def close(self) -> None:
        """Stop serving, remove the symlink and close the pty (idempotent)."""
        if self._closed:
            return
        self._closed = True
        self._stop.set()
        self._wake()
        if self._thread.ident is not None:
            self._thread.join(timeout=2.0)
        self.link.close()
        with self._watch_lock:
            self._watch.close()
        self._close_pipe()

    def _close_pipe(self) -> None:
        for fd in (self._wake_r, self._wake_w):
            try:
                os.close(fd)
            except OSError:
                pass

    def __enter__(self) -> "FobProxy":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.close()


def _floats(values) -> list[float]:
    return values.tolist() if isinstance(values, np.ndarray) else [float(v) for v in values]
