"""pyserial driver for a Flock of Birds (standalone, or a flock with or without the ERT).

Start-up (:meth:`FobDriver.initialize`), following the manual and VRPN's sequence:
optional RTS reset pulse (a pty refuses RTS with errno 25: tolerated), POINT to stop any
stream, flush; in a flock AUTO-CONFIG with the unit count (birds + the ERC) between the
required waits; group mode on; per bird format and hemisphere through RS232 TO FBB;
report rate; EXAMINE flock status (every unit accessible and running) and the error
code. POSITION SCALING is never sent to an ERT system (the ERT is fixed at 144 in).

Readings come as :class:`~arreg.tracking.readings.TrackerReadings`, one batch per read of
the port: host receive time ``t_host_s`` (monotonic, one per reading, see below), the read's
own time ``t_read_s``, FBB address (0 for a standalone unit), ``receiver2transmitter``
position in metres and quaternion (w, x, y, z), normalised once, by the record decoder.
:meth:`FobDriver.point` gives one batch (one reading per bird); :meth:`FobDriver.readings`
yields a batch per read that delivered good records. The device's quaternion is conjugated by default
(``quaternion="conjugate"``, see :mod:`arreg.tracking.fob.records` for why); ``"as-is"``
reads it like VRPN.

Receive times (:mod:`arreg.tracking.receive_times`): a read that delivered several records
of a bird (the host was late: a busy machine, a USB adapter's latency timer) got them one
record period apart, the last at the read. The driver knows that period: ``report_rate``
measurement cycles at the flock's measurement rate (``FobConfig.measurement_rate_hz``, or read
from the device at start-up: EXAMINE crystal speed and measurement rate count, the manual's
formula). So record ``i`` of the ``n`` of one bird in a read is stamped ``(n - 1 - i)``
periods before the read's time (a group, one record per bird, is one measurement: its
records share a stamp), never before the previous read (or the STREAM/POINT command), and
each bird's stamps are strictly increasing (an exact tie, which only that floor makes, moves
1 us on: the tracker log's resolution). ``t_read_s`` keeps the read's time: the latency
``arreg serve`` adds is measured from it, not from a back-dated stamp.

:meth:`FobDriver.readings` streams and recovers on its own, reporting every incident as
a :class:`RecoveryEvent` in :attr:`FobDriver.events` (and a log warning):

* ``resync``: the parser lost framing (bytes lost, garbage on the line); it finds the next
  record by itself. One event per ``resync_window_s`` with the counts; no re-initialisation.
* ``stall``: no complete record for ``stall_s``: re-initialise and restart the stream.
* ``sync-loss``: ``max_lost_records`` records' worth of bytes discarded since the last good
  record (the device is not sending what was configured): re-initialise. Random loss
  rarely kills ten records in a row (at 1 % byte loss about 0.15^10), a wrong format does.
* ``port-lost``: the port raised an I/O error (adapter unplugged, pty gone): close it,
  reopen the same path with exponential backoff, re-initialise.

Re-initialisation retries with backoff (0.1 s doubling to 1 s) for at most
``recover_timeout_s``; then :class:`FobError` says what never came back. The stream parser
runs in ``tail="hold"`` mode: a record is accepted once the next phasing byte confirms
its length, or when the line has been idle for ``idle_bytes`` byte times after it.

That wait (0.26 ms at 115200 baud, ~0.3 ms as the sleep lands) is most of what the driver adds
to a reading's latency. With ``accept_in_sync`` (``arreg serve`` turns it on) a complete record
is accepted at once while the stream is in sync (:data:`IN_SYNC_RECORDS` clean records in a
row) and the format carries redundancy the plausibility check tests (a quaternion's unit norm,
a matrix's orthonormality). What the wait alone catches is a byte inserted inside a record,
whose first ``n`` bytes then look complete: of such events, 1.7 % (standalone
POSITION/QUATERNION), 0.1 % (group mode: the address byte must match too) and 0.04 %
(POSITION/MATRIX) pass the plausibility check and are emitted damaged, the rest are dropped
(``tests/tracking/fob/test_driver_in_sync.py`` measures it) — the order of what an undetected
bit flip already does (the protocol has no checksum). The non-phasing byte left over then
counts an overrun and ends the in-sync run, so the next records wait for the idle line again.
Collection keeps the wait (off by default): a reading there is worth more than 0.3 ms.

Ports: a path, a pyserial URL, a ``sim://`` URL
(:mod:`arreg.tracking.fob.transport`), or an already open serial-like object. When the port
object has ``monotonic()`` and ``sleep()`` (the in-process transport) the driver uses
them instead of the wall clock.
"""
from __future__ import annotations

import errno
import logging
import math
import time
from dataclasses import asdict, dataclass
from typing import Iterator

import numpy as np
import serial

from arreg.calib.errors import InputError
from arreg.tracking.fob import commands as cmd
from arreg.tracking.fob import examine as ex
from arreg.tracking.fob.parser import RecordBatch, StreamParser
from arreg.tracking.fob.records import SCALAR_FORMATS, Format, Layout, decode_pose, decode_pose_one
from arreg.tracking.fob.scaling import POSITION_FULL_SCALE_IN, UNIT_FULL_SCALE, from_word
from arreg.tracking.readings import TrackerReadings
from arreg.tracking.receive_times import ReceiveTimes, periods_behind
from arreg.tracking.tracker_error import TrackerError

log = logging.getLogger(__name__)

#: quaternion norm / matrix orthonormality tolerance of the plausibility check: 14-bit
#: components are within 1.2e-4 of the truth, so genuine records are far inside it
PLAUSIBLE_TOL = 0.01
AUTOCONFIG_MIN_S = 0.6  # the manual: wait at least 600 ms after AUTO-CONFIG
IN_SYNC_RECORDS = 8  # clean records in a row before ``accept_in_sync`` skips the idle wait
#: formats whose records carry redundancy the plausibility check tests (unit norm, orthonormality)
REDUNDANT_FORMATS = frozenset({Format.QUATERNION, Format.POSITION_QUATERNION, Format.MATRIX, Format.POSITION_MATRIX})
SMALL_BATCH = 4  # records decoded one by one in plain Python up to this many (a read of one group)
STANDARD_RATE_HZ = 103.3  # the Flock's measurement rate as shipped (until start-up reads the device's)


class FobError(TrackerError):
    """A device or link failure, one line: timeouts, short replies, device error codes."""


class FobDeviceError(FobError):
    def __init__(self, code: int, context: str):
        self.code = code
        super().__init__(f"{context}: device error {code}: {ex.error_text(code)}")


@dataclass
class RecoveryEvent:
    """One incident on the link and how the driver dealt with it (host monotonic seconds).

    kind : ``resync``, ``stall``, ``sync-loss`` or ``port-lost``.
    t_s : when the driver noticed it.
    detail : one line: what was seen.
    last_record_t_s : the last good record before it (None: none yet).
    first_record_t_s : the first good record after it (None until readings resume).
    attempts : re-initialisation / reopen attempts that failed before the one that worked;
        for ``resync``, the sync losses counted in its window.
    """

    kind: str
    t_s: float
    detail: str
    last_record_t_s: float | None = None
    first_record_t_s: float | None = None
    attempts: int = 0

    @property
    def gap_s(self) -> float | None:
        """Seconds without readings: last good record before to first good record after."""
        if self.first_record_t_s is None or self.last_record_t_s is None:
            return None
        return self.first_record_t_s - self.last_record_t_s

    @property
    def recovery_s(self) -> float | None:
        """Seconds from noticing the incident to the first good record after it."""
        return None if self.first_record_t_s is None else self.first_record_t_s - self.t_s

    def to_json(self) -> dict:
        return {**asdict(self), "gap_s": self.gap_s, "recovery_s": self.recovery_s}


@dataclass(frozen=True)
class FobConfig:
    """Driver settings. Waits default to the manual's/VRPN's; shorten them for the emulator."""

    birds: int = 1
    ert: bool = False
    standalone: bool | None = None  # default: birds == 1 and not ert
    format: Format = Format.POSITION_QUATERNION
    hemisphere: str = "lower"
    report_rate: int = 1
    # the flock's measurement cycles per second (None: read from the device at start-up);
    # with ``report_rate`` it gives the record period that spaces a read's receive times
    measurement_rate_hz: float | None = None
    quaternion: str = "conjugate"
    addressing: str = "normal"  # FBB addressing mode set by the DIP switches
    button: bool = False  # BUTTON MODE 1: a button byte after each record
    long_range_72in: bool = False  # POSITION SCALING 1; refused with the ERT
    baud: int = 115200
    rts_reset: bool = True
    rts_pulse_s: float = 1.0
    reset_wait_s: float = 2.0
    autoconfig_wait_before_s: float = 0.6
    # None: after the manual's 600 ms, poll FLOCK SYSTEM STATUS until every unit runs, within
    # autoconfig_bound_s (what VRPN waits in all cases); a number: that fixed wait instead.
    autoconfig_wait_after_s: float | None = None
    autoconfig_bound_s: float = 10.0
    reply_timeout_s: float = 0.5
    stall_s: float = 2.0
    max_lost_records: int = 10  # records' worth of bytes discarded in a row: re-initialise
    resync_window_s: float = 1.0  # one ``resync`` event per window
    recover_timeout_s: float = 30.0  # give up re-initialising / reopening after this long
    idle_bytes: float = 3.0  # line idle this many byte times after a record: accept it
    # in sync (IN_SYNC_RECORDS clean records in a row) accept a complete, plausible record at
    # once instead of waiting for the idle line: for live serving (see the module doc)
    accept_in_sync: bool = False
    distrust_after_discard: bool = True  # drop a streamed record that follows discarded bytes

    def __post_init__(self) -> None:
        if self.ert and self.long_range_72in:
            raise ValueError("POSITION SCALING is not for an ERT system (fixed at 144 in)")
        cmd.hemisphere(self.hemisphere)
        cmd.report_rate(self.report_rate)
        if self.measurement_rate_hz is not None and not self.measurement_rate_hz > 0:
            raise ValueError(f"measurement rate must be > 0 Hz, got {self.measurement_rate_hz}")
        for a in self.addresses:
            if a:
                cmd.to_fbb(a, self.addressing)  # raises if the flock does not fit the mode

    @property
    def is_standalone(self) -> bool:
        return self.standalone if self.standalone is not None else (self.birds == 1 and not self.ert)

    @property
    def addresses(self) -> list[int]:
        """FBB addresses of the sensors: 0 standalone, 1..n, or 2..n+1 behind the ERC."""
        if self.is_standalone:
            return [0]
        first = 2 if self.ert else 1
        return list(range(first, first + self.birds))

    @property
    def full_scale_in(self) -> float:
        if self.ert:
            return POSITION_FULL_SCALE_IN["ert"]
        return POSITION_FULL_SCALE_IN["scaling1" if self.long_range_72in else "standard"]

    @property
    def layout(self) -> Layout:
        return Layout(self.format, group=not self.is_standalone, button=self.button)


@dataclass(frozen=True)
class FobInfo:
    units: list[dict]  # per FBB address: model id, revision, status, crystal, rate, error
    flock: list[ex.UnitStatus]

    def to_json(self) -> dict:
        return {"units": self.units, "flock": [vars(u) for u in self.flock]}


def open_port(port: str, baud: int = 115200, timeout: float = 0.1):
    """A pyserial port (8N1, no flow control) for a path, pyserial URL or ``sim://`` URL."""
    if port.startswith("sim://"):
        from arreg.tracking.fob.transport import open_sim_url

        return open_sim_url(port, timeout=timeout)
    try:
        return serial.serial_for_url(port, baudrate=baud, bytesize=8, parity="N", stopbits=1,
                                     xonxoff=False, rtscts=False, dsrdtr=False, timeout=timeout,
                                     exclusive=True)
    except serial.SerialException as exc:
        err = getattr(exc, "errno", None)
        text = str(exc)
        if err == errno.ENOENT or "No such file" in text:
            reason = "no such serial port"
        elif err in (errno.EBUSY, errno.EAGAIN) or "busy" in text.lower() or "lock" in text.lower():
            reason = "port busy (open in another program)"
        else:
            reason = f"cannot open port ({text.splitlines()[0] if text else type(exc).__name__})"
        raise InputError(port, None, reason) from None


class FobDriver:
    """``with FobDriver("/dev/ttyUSB0", FobConfig(birds=2, ert=True)) as fob: fob.point()``."""

    def __init__(self, port, config: FobConfig = FobConfig()):
        self.config = config
        self.path = port if isinstance(port, str) else None  # reopened after a port loss
        self.port = open_port(port, config.baud) if isinstance(port, str) else port
        self._now = getattr(self.port, "monotonic", time.monotonic)
        self._sleep = getattr(self.port, "sleep", time.sleep)
        self.clock = self._now  # the Tracker contract's clock of t_host_s
        self.parser = StreamParser(config.layout, tail="hold")
        self._addresses = frozenset(config.addresses)
        self._sync_mark = (-1, -1, 0)  # (discarded bytes, overruns, records) when the last clean run began
        self.accepted_in_sync = 0  # records accepted without the idle-line wait
        self.reinitialisations = 0
        self.reopenings = 0
        self.implausible = 0  # well-framed records dropped by the content check
        self.distrusted = 0  # well-framed records dropped because they followed discarded bytes
        self.events: list[RecoveryEvent] = []
        self.streaming = False
        self.autoconfig_s: float | None = None  # the wait after the last AUTO-CONFIG (measured or fixed)
        self.measurement_rate_hz = config.measurement_rate_hz or STANDARD_RATE_HZ  # start-up reads it
        self.receive_times = ReceiveTimes()

    # --- low level ---------------------------------------------------------------------

    def send(self, data: bytes) -> None:
        self.port.write(data)
        self.port.flush()

    def _read_exact(self, n: int, what: str) -> bytes:
        deadline = self._now() + self.config.reply_timeout_s
        out = bytearray()
        while len(out) < n and self._now() < deadline:
            out += self.port.read(n - len(out))
        if not out:
            raise FobError(f"no reply to {what} within {self.config.reply_timeout_s:g} s")
        if len(out) != n:
            raise FobError(f"{what}: expected {n} reply bytes, got {len(out)}")
        return bytes(out)

    def _for(self, address: int | None, command: bytes) -> bytes:
        return cmd.for_bird(address, command, self.config.addressing)

    def examine(self, param: int, address: int | None = None) -> bytes:
        """Raw EXAMINE VALUE reply of the right length (flock status: per addressing mode)."""
        p = ex.PARAMETERS[param]
        n = ex.FLOCK_STATUS_LEN[self.config.addressing] if param == 36 else p.examine_len
        self.port.reset_input_buffer()
        self.send(self._for(address, cmd.examine(param)))
        where = f" of bird {address}" if address else ""
        return self._read_exact(n, f"EXAMINE {p.name} (param {param}){where}")

    def error_code(self, address: int | None = None) -> int:
        return self.examine(10, address)[0]

    def wait_until_running(self, bound_s: float = 10.0, poll_s: float = 0.1) -> float:
        """Seconds until every configured unit (the ERC and the birds) reports accessible and
        running in FLOCK SYSTEM STATUS (EXAMINE 36), counted from the call; call it right after
        AUTO-CONFIG. Waits at least the manual's 600 ms; :class:`FobError` after ``bound_s``."""
        expected = ([1] if self.config.ert else []) + self.config.addresses
        t0 = self._now()
        self._sleep(AUTOCONFIG_MIN_S)
        while True:
            try:
                status = {u.address: u for u in ex.decode_flock_status(self.examine(36))}
                if all(a in status and status[a].accessible and status[a].running for a in expected):
                    return self._now() - t0
            except FobError:  # busy configuring: no reply or a short one
                pass
            if self._now() - t0 >= bound_s:
                raise FobError(f"AUTO-CONFIG: units {expected} not all running after {bound_s:g} s")
            self._sleep(poll_s)

    def check_error(self, context: str, address: int | None = None) -> None:
        code = self.error_code(address)
        if code:
            raise FobDeviceError(code, context)

    # --- start-up ----------------------------------------------------------------------

    def _reset_line(self) -> None:
        try:
            self.port.rts = True
            self._sleep(self.config.rts_pulse_s)
            self.port.rts = False
        except OSError as exc:  # errno 25 (ENOTTY) on a pseudo-terminal
            log.debug("RTS reset not possible on this port (%s); continuing", exc)
            return
        self._sleep(self.config.reset_wait_s)

    def initialize(self) -> None:
        c = self.config
        self.streaming = False
        if c.rts_reset:
            self._reset_line()
        # RUN: wake a flock its last host put to SLEEP (this driver's close() does), which the RTS
        # reset would have done where RTS cannot reach the device (a pty, an adapter without it)
        self.send(cmd.run())
        self.send(cmd.point())
        self._sleep(0.05)
        self.port.reset_input_buffer()
        if not c.is_standalone:
            self._sleep(c.autoconfig_wait_before_s)
            self.error_code()  # clears what POINT raises on a flock not configured yet
            n_units = c.birds + int(c.ert)
            self.send(cmd.auto_config(n_units))
            if c.autoconfig_wait_after_s is None:
                self.autoconfig_s = self.wait_until_running(c.autoconfig_bound_s)
            else:
                self._sleep(c.autoconfig_wait_after_s)
                self.autoconfig_s = c.autoconfig_wait_after_s
            self.port.reset_input_buffer()
            self.check_error(f"AUTO-CONFIG ({n_units} units)")
            self.send(cmd.group_mode(True))
        setup = bytearray()
        for a in c.addresses:
            setup += self._for(a, cmd.set_format(c.format))
            setup += self._for(a, cmd.hemisphere(c.hemisphere))
            if c.button:
                setup += self._for(a, cmd.command("BUTTON MODE", b"\x01"))
            if c.long_range_72in:
                setup += self._for(a, cmd.change(3, ex.to_reply_word(1)))
        setup += cmd.report_rate(c.report_rate)
        self.send(bytes(setup))
        if not c.is_standalone:
            self._check_flock()
        self.check_error("start-up")
        if c.measurement_rate_hz is None:
            self.measurement_rate_hz = self._device_rate_hz()
        self.parser.reset(c.layout)

    def _device_rate_hz(self) -> float:
        """The measurement rate of the unit on the port (the master sets the flock's), Hz."""
        crystal = ex.word(self.examine(2))
        count = ex.word(self.examine(6))
        rate = ex.measurement_rate_hz(count, crystal) if crystal > 0 and count > 0 else 0.0
        if not 1.0 <= rate <= 1000.0:  # not a rate a flock runs at: keep the standard one, say so
            log.warning("Flock of Birds: measurement rate %.3g Hz from crystal %d MHz, count %d is implausible; "
                        "spacing receive times at %g Hz", rate, crystal, count, STANDARD_RATE_HZ)
            return STANDARD_RATE_HZ
        return rate

    @property
    def record_period_s(self) -> float:
        """Seconds between two streamed records of one bird: ``report_rate`` measurement cycles."""
        return self.config.report_rate / self.measurement_rate_hz

    def _check_flock(self) -> None:
        units = ex.decode_flock_status(self.examine(36))
        expected = ([1] if self.config.ert else []) + self.config.addresses
        bad = [u.address for u in units if u.address in expected and not (u.accessible and u.running)]
        if bad:
            raise FobError(f"flock status: unit(s) {bad} not accessible and running after AUTO-CONFIG")

    # --- information -------------------------------------------------------------------

    def info(self) -> FobInfo:
        """Model id, revision, status, crystal, measurement rate and error code per unit."""
        c = self.config
        addresses = [0] if c.is_standalone else ([1] if c.ert else []) + c.addresses
        units = []
        for a in addresses:
            crystal = ex.word(self.examine(2, a or None))
            count = ex.word(self.examine(6, a or None))
            status = ex.BirdStatus.from_reply(self.examine(0, a or None))
            code = self.error_code(a or None)
            units.append({
                "address": a, "model_id": ex.decode_model_id(self.examine(15, a or None)),
                "revision": ex.decode_revision(self.examine(1, a or None)),
                "status": {k: (v.name if isinstance(v, Format) else v) for k, v in vars(status).items()},
                "crystal_mhz": crystal, "measurement_rate_hz": round(ex.measurement_rate_hz(count, crystal), 3),
                "error_code": code, "error": ex.error_text(code)})
        flock = [] if c.is_standalone else [u for u in ex.decode_flock_status(self.examine(36)) if u.accessible]
        return FobInfo(units, flock)

    # --- readings ----------------------------------------------------------------------

    def _stamped(self, t: float, bird: list[int], position, quat, button) -> TrackerReadings:
        """Readings of one read at ``t``: each its own receive time (see the module doc)."""
        t_host = self.receive_times.stamps(t, bird, periods_behind(bird, self.record_period_s))
        return TrackerReadings(t_host, np.array(bird, dtype=int), position, quat, button,
                               t_read_s=np.full(len(bird), t))

    def _to_readings(self, batch: RecordBatch, t: float, streaming: bool = False) -> TrackerReadings:
        """The plausible records of ``batch``, read at ``t``, as readings."""
        if len(batch) <= SMALL_BATCH and self.config.format in SCALAR_FORMATS:
            return self._few_to_readings(batch, t, streaming)
        keep = self._plausible(batch)
        n_in = len(keep)
        n = int(keep.sum())
        self.implausible += n_in - n
        if streaming and self.config.distrust_after_discard and batch.after_discard is not None \
                and batch.after_discard.any():
            # garbage inserted inside a record can end in a phasing byte that frames the
            # record's genuine tail: such a record always follows discarded bytes
            self.distrusted += int((keep & batch.after_discard).sum())
            keep &= ~batch.after_discard
            n = int(keep.sum())
        # every record kept (the usual case): no masked copies, which cost more than the decode
        pick = slice(None) if n == n_in else keep
        pos, quat = decode_pose(batch.words[pick], self.config.format, self.config.full_scale_in,
                                self.config.quaternion)
        bird = [0] * n if batch.address is None else batch.address[pick].astype(int).tolist()
        button = None if batch.button is None else batch.button[pick].astype(int)
        return self._stamped(t, bird, pos, quat, button)

    def _few_to_readings(self, batch: RecordBatch, t: float, streaming: bool) -> TrackerReadings:
        """:meth:`_to_readings` for a read of one record group, record by record in plain Python
        (numpy's per-call cost is most of a few records' decode): the same checks, counts and bits."""
        c = self.config
        fmt = c.format
        address = None if batch.address is None else batch.address.tolist()
        button = None if batch.button is None else batch.button.tolist()
        distrust = streaming and c.distrust_after_discard and batch.after_discard is not None
        after = batch.after_discard.tolist() if distrust else None
        birds, positions, quats, buttons = [], [], [], []
        for i, words in enumerate(batch.words.tolist()):
            if not self._plausible_one(words, None if address is None else address[i]):
                self.implausible += 1
                continue
            if after is not None and after[i]:
                self.distrusted += 1
                continue
            position, quat = decode_pose_one(words, fmt, c.full_scale_in, c.quaternion)
            birds.append(0 if address is None else address[i])
            positions.append(position)
            quats.append(quat)
            if button is not None:
                buttons.append(button[i])
        n = len(birds)
        return self._stamped(t, birds, np.array(positions, dtype=float).reshape(n, 3) if fmt.has_position else None,
                             np.array(quats, dtype=float).reshape(n, 4) if fmt.has_orientation else None,
                             None if button is None else np.array(buttons, dtype=int))

    def _plausible_one(self, words: list[int], address: int | None) -> bool:
        """:meth:`_plausible` of one record (a format of :data:`SCALAR_FORMATS`)."""
        if address is not None and address not in self._addresses:
            return False
        if self.config.format is Format.POSITION:
            return True
        q = [w / 32768.0 * UNIT_FULL_SCALE for w in words[-4:]]
        return abs(math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]) - 1.0) < PLAUSIBLE_TOL

    def _plausible(self, batch) -> np.ndarray:
        """(M,) bool: records that can be what the device sent.

        Framing cannot catch garbage that happens to look like a record (the protocol has no
        checksum); content can, where it is redundant: a group-mode address must be one of the
        flock's sensors, a quaternion must have unit norm and a matrix must be a rotation
        (within a few quantisation steps).
        """
        keep = np.ones(len(batch), dtype=bool)
        if not len(batch):
            return keep
        if batch.address is not None:  # (np.isin costs 10x this on a few records)
            keep &= (batch.address[:, None] == np.asarray(self.config.addresses)[None, :]).any(axis=1)
        fmt = self.config.format
        if fmt in (Format.QUATERNION, Format.POSITION_QUATERNION):
            q = from_word(batch.words[:, -4:], UNIT_FULL_SCALE)
            keep &= np.abs(np.sqrt((q * q).sum(axis=1)) - 1.0) < PLAUSIBLE_TOL
        elif fmt in (Format.MATRIX, Format.POSITION_MATRIX):
            m = from_word(batch.words[:, -9:], UNIT_FULL_SCALE).reshape(-1, 3, 3)
            keep &= np.abs(m @ m.transpose(0, 2, 1) - np.eye(3)).max(axis=(1, 2)) < PLAUSIBLE_TOL
        return keep

    def point(self) -> TrackerReadings:
        """One reading per bird (group mode: all birds, lowest address first)."""
        if self.streaming:
            self.stop()
        n = len(self.config.addresses)
        self.port.reset_input_buffer()
        self.parser.reset()
        self.send(cmd.point())
        self.receive_times.not_before(self._now())  # the reply comes after the command
        data = self._read_exact(n * self.config.layout.n_bytes, "POINT")
        t = self._now()
        # the reply is complete: its last record needs no next phasing byte
        readings = self._to_readings(_join(self.parser.feed(data), self.parser.flush()), t)
        if len(readings) != n:
            raise FobError(f"POINT: {len(readings)} well-framed record(s) of {n} expected")
        return readings

    def start_stream(self) -> None:
        self.port.reset_input_buffer()
        self.parser.reset()
        self.send(cmd.stream())
        self.receive_times.not_before(self._now())  # no record of the stream arrived before it was asked for
        self.streaming = True

    def stop(self) -> None:
        self.send(cmd.stream_stop())
        self.streaming = False
        self._sleep(0.02)
        self.port.reset_input_buffer()

    def readings(self, count: int | None = None) -> Iterator[TrackerReadings]:
        """Stream readings (``count`` of them, or forever), recovering from faults (see the module doc).

        One batch per read of the port that delivered good records; with ``count`` the last
        batch is cut so that exactly ``count`` readings come out.
        """
        c = self.config
        self.start_stream()
        chunk = c.layout.n_bytes * len(c.addresses)
        idle_s = c.idle_bytes * 10.0 / c.baud
        last_record = self._now()
        discarded_at_record = self.parser.discarded_bytes  # at the last good record
        resync_event: RecoveryEvent | None = None
        open_events: list[RecoveryEvent] = []  # waiting for the first good record
        emitted = 0
        while count is None or emitted < count:
            resyncs_before = self.parser.resyncs
            try:
                data = self.port.read(max(chunk, getattr(self.port, "in_waiting", 0) or 0))
                t = self._now()  # receive time, also of a record confirmed by the idle line below
                batch = self.parser.feed(data)
                if self.parser.holding and not self._waiting():
                    if self._in_sync():
                        batch = _join(batch, self.parser.flush())
                        self.accepted_in_sync += 1
                    else:
                        self._sleep(idle_s)  # a record at the end of what arrived: is the line idle?
                        if not self._waiting():
                            batch = _join(batch, self.parser.flush())
            except (OSError, serial.SerialException) as exc:
                self._recover("port-lost", f"port error: {_one_line(exc)}", last_record, open_events, lost=True)
                discarded_at_record = self.parser.discarded_bytes
                continue
            new_resyncs = self.parser.resyncs - resyncs_before
            if new_resyncs:
                if resync_event is None or t - resync_event.t_s > c.resync_window_s:
                    resync_event = RecoveryEvent("resync", t, "", last_record)
                    self.events.append(resync_event)
                    open_events.append(resync_event)
                resync_event.attempts += new_resyncs  # for resync: sync losses in this window
                resync_event.detail = f"{resync_event.attempts} sync loss(es) within {c.resync_window_s:g} s"
                log.info("Flock of Birds: %s", resync_event.detail)
            good = self._to_readings(batch, t, streaming=True)
            if len(good):
                last_record = t
                discarded_at_record = self.parser.discarded_bytes
                for event in open_events:
                    event.first_record_t_s = t
                open_events.clear()
                if count is not None and emitted + len(good) >= count:
                    yield good[:count - emitted]
                    return
                emitted += len(good)
                yield good
            lost_bytes = self.parser.discarded_bytes - discarded_at_record
            if t - last_record >= c.stall_s:
                self._recover("stall", f"no record for {t - last_record:.1f} s", last_record, open_events)
            elif lost_bytes >= c.max_lost_records * c.layout.n_bytes:
                self._recover("sync-loss", f"{lost_bytes} bytes and no good record", last_record, open_events)
            else:
                continue
            discarded_at_record = self.parser.discarded_bytes

    def _in_sync(self) -> bool:
        """Whether a held record may be accepted without the idle-line wait: ``accept_in_sync``
        is on, the format has content the plausibility check can test (a quaternion or a
        matrix) and the last :data:`IN_SYNC_RECORDS` records came with no byte discarded and no
        overrun (an overrun, non-phasing bytes after an accepted record, ends it)."""
        c, p = self.config, self.parser
        if not c.accept_in_sync or c.format not in REDUNDANT_FORMATS:
            return False
        if (p.discarded_bytes, p.overruns) != self._sync_mark[:2]:
            self._sync_mark = (p.discarded_bytes, p.overruns, p.records)
        return p.records - self._sync_mark[2] >= IN_SYNC_RECORDS

    def _waiting(self) -> int:
        return getattr(self.port, "in_waiting", 0) or 0

    def _recover(self, kind: str, why: str, last_record: float, open_events: list, lost: bool = False) -> None:
        """Re-initialise (after reopening the port if it was lost), with bounded backoff."""
        c = self.config
        event = RecoveryEvent(kind, self._now(), why, last_record)
        self.events.append(event)
        open_events.append(event)
        log.warning("Flock of Birds: %s; %s", why, "reopening the port" if lost else "re-initialising")
        deadline = self._now() + c.recover_timeout_s
        delay = 0.1
        while True:
            if lost and self.path is None:
                raise FobError(f"the port was lost ({why}) and was given as an open object: nothing to reopen")
            try:
                if lost:
                    self._reopen()
                    lost = False
                self.reinitialisations += 1
                self.initialize()
                self.start_stream()
                return
            except (FobError, InputError, OSError, serial.SerialException) as exc:
                lost = lost or isinstance(exc, (OSError, serial.SerialException, InputError))
                if self._now() + delay > deadline:
                    what = f"port {self.path}" if lost and self.path else "the Flock of Birds"
                    raise FobError(f"{what} did not recover within {c.recover_timeout_s:g} s after "
                                   f"{kind} ({why}); last error: {_one_line(exc)}") from None
                event.attempts += 1
                log.warning("Flock of Birds: recovery attempt %d failed (%s); retrying in %.1f s",
                            event.attempts, _one_line(exc), delay)
                self._sleep(delay)
                delay = min(2 * delay, 1.0)

    def _reopen(self) -> None:
        """Close the lost port and open its path again (raises while it is still missing)."""
        try:
            self.port.close()
        except (OSError, serial.SerialException):
            pass
        self.port = open_port(self.path, self.config.baud)
        self.reopenings += 1

    def meta(self) -> dict[str, str]:
        """What a tracker log's header records about this flock."""
        name = self.path if self.path is not None else getattr(self.port, "port", None) or type(self.port).__name__
        return {"port": str(name), "quaternion": self.config.quaternion,
                "birds": ",".join(map(str, self.config.addresses))}

    def health(self) -> dict:
        """Counters and the recovery events so far (JSON-ready)."""
        p = self.parser
        return {"records": p.records, "resyncs": p.resyncs, "discarded_bytes": p.discarded_bytes,
                "overruns": p.overruns, "accepted_in_sync": self.accepted_in_sync,
                "implausible": self.implausible, "distrusted": self.distrusted,
                "reinitialisations": self.reinitialisations, "reopenings": self.reopenings,
                "dropped": {"implausible": self.implausible, "distrusted": self.distrusted},
                "events": [e.to_json() for e in self.events]}

    def close(self) -> None:
        """Stop streaming, put the flock to SLEEP, close the port (errors ignored)."""
        try:
            if getattr(self.port, "is_open", True):
                self.send(cmd.stream_stop() + cmd.sleep())
        except (OSError, serial.SerialException):
            pass
        finally:
            self.port.close()

    def __enter__(self) -> "FobDriver":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _join(a: RecordBatch, b: RecordBatch) -> RecordBatch:
    """Two record batches as one (b is usually the single record a flush gave)."""
    if not len(b):
        return a
    if not len(a):
        return b
    cat = (lambda x, y: None if x is None else np.concatenate([x, y]))
    return type(a)(np.concatenate([a.words, b.words]), cat(a.address, b.address), cat(a.button, b.button),
                   cat(a.metal, b.metal), cat(a.offset, b.offset), cat(a.after_discard, b.after_discard))


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__
