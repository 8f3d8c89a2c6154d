"""pyserial driver for a Flock of Birds (standalone, or a flock with or without the ERT).

Start-up (:meth:`FobDriver.initialize`), following the manual and VRPN's sequence:
optional RTS reset pulse (a pty refuses RTS with errno 25: tolerated), POINT to stop any
stream, flush; in a flock AUTO-CONFIG with the unit count (birds + the ERC) between the
required waits; group mode on; per bird format and hemisphere through RS232 TO FBB;
report rate; EXAMINE flock status (every unit accessible and running) and the error
code. POSITION SCALING is never sent to an ERT system (the ERT is fixed at 144 in).

Readings are :class:`FobReading`: host receive time (monotonic), FBB address (0 for a
standalone unit), ``receiver2transmitter`` position in metres and quaternion (w, x, y, z).
The device's quaternion is conjugated by default (``quaternion="conjugate"``, see
:mod:`tracking.fob.records` for why); ``"as-is"`` reads it like VRPN.

:meth:`FobDriver.readings` streams; if no complete record arrives for ``stall_s`` or the
parser loses sync ``max_resyncs`` times within ``resync_window_s``, it logs a warning,
re-initialises and continues. Ports: a path, a pyserial URL, a ``sim://`` URL
(:mod:`tracking.fob.transport`), or an already open serial-like object. When the port
object has ``monotonic()`` and ``sleep()`` (the in-process transport) the driver uses
them instead of the wall clock.
"""
from __future__ import annotations

import errno
import logging
import time
from dataclasses import dataclass
from typing import Iterator

import numpy as np
import serial

from calib.errors import InputError
from calib.transforms import Pose
from tracking.fob import commands as cmd
from tracking.fob import examine as ex
from tracking.fob.parser import StreamParser
from tracking.fob.records import Format, Layout, decode_pose
from tracking.fob.scaling import POSITION_FULL_SCALE_IN

log = logging.getLogger(__name__)


class FobError(RuntimeError):
    """A device or link failure, one line: timeouts, short replies, device error codes."""


class FobDeviceError(FobError):
    def __init__(self, code: int, context: str):
        self.code = code
        super().__init__(f"{context}: device error {code}: {ex.error_text(code)}")


@dataclass(frozen=True)
class FobReading:
    """One record. Position (3,) metres and quaternion (4,) (w, x, y, z), receiver2transmitter;
    either is None when the format lacks it."""

    t_host_s: float
    bird: int
    position_m: np.ndarray | None
    quat_wxyz: np.ndarray | None
    button: int | None = None

    @property
    def receiver2transmitter(self) -> Pose:
        if self.position_m is None or self.quat_wxyz is None:
            raise ValueError("this reading's format lacks position or orientation")
        return Pose(self.position_m, self.quat_wxyz, "receiver", "transmitter")


@dataclass(frozen=True)
class FobConfig:
    """Driver settings. Waits default to the manual's/VRPN's; shorten them for the emulator."""

    birds: int = 1
    ert: bool = False
    standalone: bool | None = None  # default: birds == 1 and not ert
    format: Format = Format.POSITION_QUATERNION
    hemisphere: str = "lower"
    report_rate: int = 1
    quaternion: str = "conjugate"
    addressing: str = "normal"  # FBB addressing mode set by the DIP switches
    button: bool = False  # BUTTON MODE 1: a button byte after each record
    long_range_72in: bool = False  # POSITION SCALING 1; refused with the ERT
    baud: int = 115200
    rts_reset: bool = True
    rts_pulse_s: float = 1.0
    reset_wait_s: float = 2.0
    autoconfig_wait_before_s: float = 0.6
    autoconfig_wait_after_s: float = 10.0  # VRPN waits 10 s; the manual asks for >= 600 ms
    reply_timeout_s: float = 0.5
    stall_s: float = 2.0
    max_resyncs: int = 5
    resync_window_s: float = 1.0

    def __post_init__(self) -> None:
        if self.ert and self.long_range_72in:
            raise ValueError("POSITION SCALING is not for an ERT system (fixed at 144 in)")
        cmd.hemisphere(self.hemisphere)
        cmd.report_rate(self.report_rate)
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

    def as_dict(self) -> dict:
        return {"units": self.units, "flock": [vars(u) for u in self.flock]}


def open_port(port: str, baud: int = 115200, timeout: float = 0.1):
    """A pyserial port (8N1, no flow control) for a path, pyserial URL or ``sim://`` URL."""
    if port.startswith("sim://"):
        from tracking.fob.transport import open_sim_url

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
        self.port = open_port(port, config.baud) if isinstance(port, str) else port
        self._now = getattr(self.port, "monotonic", time.monotonic)
        self._sleep = getattr(self.port, "sleep", time.sleep)
        self.parser = StreamParser(config.layout)
        self.reinitialisations = 0
        self.streaming = False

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
        self.send(cmd.point())
        self._sleep(0.05)
        self.port.reset_input_buffer()
        if not c.is_standalone:
            self._sleep(c.autoconfig_wait_before_s)
            self.error_code()  # clears what POINT raises on a flock not configured yet
            n_units = c.birds + int(c.ert)
            self.send(cmd.auto_config(n_units))
            self._sleep(c.autoconfig_wait_after_s)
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
        self.parser.reset(c.layout)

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

    def _to_readings(self, batch, t: float) -> list[FobReading]:
        pos, quat = decode_pose(batch.words, self.config.format, self.config.full_scale_in, self.config.quaternion)
        birds = batch.address if batch.address is not None else np.zeros(len(batch), dtype=int)
        return [FobReading(t, int(birds[i]), None if pos is None else pos[i], None if quat is None else quat[i],
                           None if batch.button is None else int(batch.button[i]))
                for i in range(len(batch))]

    def point(self) -> list[FobReading]:
        """One reading per bird (group mode: all birds, lowest address first)."""
        if self.streaming:
            self.stop()
        n = len(self.config.addresses)
        self.port.reset_input_buffer()
        self.parser.reset()
        self.send(cmd.point())
        data = self._read_exact(n * self.config.layout.n_bytes, "POINT")
        t = self._now()
        readings = self._to_readings(self.parser.feed(data), t)
        if len(readings) != n:
            raise FobError(f"POINT: {len(readings)} well-framed record(s) of {n} expected")
        return readings

    def start_stream(self) -> None:
        self.port.reset_input_buffer()
        self.parser.reset()
        self.send(cmd.stream())
        self.streaming = True

    def stop(self) -> None:
        self.send(cmd.stream_stop())
        self.streaming = False
        self._sleep(0.02)
        self.port.reset_input_buffer()

    def readings(self, count: int | None = None) -> Iterator[FobReading]:
        """Stream readings (``count`` of them, or forever), recovering from stalls and sync loss."""
        self.start_stream()
        chunk = self.config.layout.n_bytes * len(self.config.addresses)
        last_record = self._now()
        resync_times: list[float] = []
        emitted = 0
        while count is None or emitted < count:
            data = self.port.read(max(chunk, getattr(self.port, "in_waiting", 0) or 0))
            t = self._now()
            before = self.parser.resyncs
            batch = self.parser.feed(data)
            resync_times += [t] * (self.parser.resyncs - before)
            resync_times = [r for r in resync_times if t - r <= self.config.resync_window_s]
            if len(batch):
                last_record = t
                for reading in self._to_readings(batch, t):
                    yield reading
                    emitted += 1
                    if count is not None and emitted >= count:
                        return
            stalled = t - last_record >= self.config.stall_s
            if stalled or len(resync_times) >= self.config.max_resyncs:
                why = f"no record for {t - last_record:.1f} s" if stalled else f"{len(resync_times)} sync losses"
                log.warning("Flock of Birds: %s; re-initialising", why)
                self.reinitialisations += 1
                try:
                    self.initialize()
                    self.start_stream()
                except FobError as exc:  # still dead: try again after another stall period
                    log.warning("Flock of Birds: re-initialisation failed (%s); retrying", exc)
                last_record = self._now()
                resync_times.clear()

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
