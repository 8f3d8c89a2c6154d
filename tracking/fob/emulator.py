"""A Flock of Birds as a state machine over bytes and a device clock.

The emulator is passive and clock-driven so the same object serves a pseudo-terminal
(wall clock) and the in-process transport (a simulated clock):

* :meth:`FobEmulator.receive` takes host bytes at time ``t``; commands may be split
  across writes or packed several per write;
* :meth:`FobEmulator.output_until` returns the bytes the device has sent by time ``t``
  (stream records are scheduled on the absolute measurement grid ``k / rate``, so a
  late caller gets every record, never a gap);
* :meth:`FobEmulator.next_output_time` says when more output will appear.

Behaviour follows the fact sheet: unknown commands and parameters set error code 6 and
are skipped; a flock measures only after AUTO-CONFIG; RS232 TO FBB prefixes route one
command to one bird; group mode makes POINT/STREAM on the master return one record per
running bird, each followed by its address byte. The hemisphere resolves the dipole's
sign ambiguity (a receiver on the wrong side is reported mirrored through the
transmitter). ANGLE ALIGN, REFERENCE FRAME, OFFSET and BORESIGHT change the reported
pose as :mod:`arreg.tracking.fob.output_frames` defines. SYNC (CRT synchronisation) is
accepted and shown in the bird status, but there is no CRT here: measurements stay on the
internal clock grid, and SYNC 255 answers 4 zero bytes (no CRT pick-up signal). METAL
adds its byte (always 0).
"""
from __future__ import annotations

import math
from collections import deque

import numpy as np

from arreg.tracking.fob import commands as cmd
from arreg.tracking.fob import emulator_params as params
from arreg.tracking.fob import examine as ex
from arreg.tracking.fob.faults import Faults
from arreg.tracking.fob.output_frames import OutputFrames, angles_from_sincos, offset_from_words
from arreg.tracking.fob.records import Layout, encode_pose, encode_record
from arreg.tracking.fob.scaling import POSITION_FULL_SCALE_IN
from arreg.tracking.fob.pose_sources import PoseSource
from arreg.tracking.fob.units import EmulatorConfig, Unit

HEMISPHERE_AXIS = {"forward": (0, 1), "aft": (0, -1), "right": (1, 1), "left": (1, -1),
                   "lower": (2, 1), "upper": (2, -1)}  # (axis, sign), Z down
STREAM_BLOCK = 32  # stream measurements computed per call of a batched pose source


class FobEmulator:
    """Device state machine. Times are device seconds (any monotonic origin)."""

    def __init__(self, source: PoseSource, config: EmulatorConfig = EmulatorConfig(),
                 faults: Faults | None = None):
        self.source = source
        self.config = config
        self.faults = faults or Faults()
        self.power_on(0.0)

    # --- state -------------------------------------------------------------------------

    def power_on(self, t_s: float) -> None:
        """Power-up (or RTS reset): POINT mode, POSITION/ANGLES, group off, unconfigured flock."""
        self.units = self.config.build_units()
        self.master = min(self.units)
        self.configured = set(self.units) if self.config.is_standalone else set()
        self.asleep = False
        self.group = False
        self.report_every = 1
        self.rate_count = ex.count_for_rate(self.source.measurement_rate_hz, self.config.crystal_mhz)
        self.error_code = 0
        self.xoff = False
        self.button_state = 0  # what BUTTON READ and the button byte report (tests set it)
        self.streaming: int | None = None  # target address while streaming
        self._tick = 0  # index of the next measurement on the grid k / rate
        self._pending = bytearray()
        self._target: int | None = None
        self._out: deque[tuple[float, bytes]] = deque()
        self._line_free_s = t_s
        self.transmitter = (self.master, 0)  # (address, number) selected by NEXT TRANSMITTER
        self.frames = {a: OutputFrames() for a in self.units}  # ALIGN, REFERENCE FRAME, OFFSET, BORESIGHT
        self.crt_sync = 0  # SYNC mode byte
        self._pose_cache: dict = {}

    @property
    def measurement_rate_hz(self) -> float:
        return ex.measurement_rate_hz(self.rate_count, self.config.crystal_mhz)

    def running(self, address: int) -> bool:
        """Whether the unit at ``address`` is configured and awake."""
        return address in self.configured and not self.asleep

    def _sensors(self) -> list[int]:
        return [a for a in sorted(self.units) if self.units[a].has_sensor and self.running(a)]

    def set_error(self, code: int) -> None:
        self.error_code = code

    # --- host -> device ----------------------------------------------------------------

    def receive(self, data: bytes, t_s: float) -> None:
        """Host bytes arriving at ``t_s``; complete commands are executed at once."""
        self.advance(t_s)
        self._pending += data
        while self._pending and self._step(t_s):
            pass

    def _step(self, t_s: float) -> bool:
        """Execute one command (or prefix) from the pending bytes; False if incomplete."""
        p = self._pending
        b = p[0]
        mode = self.config.addressing
        if b == cmd.SUPER_EXPANDED_PREFIX and mode == "super-expanded":
            if len(p) < 2:
                return False
            self._target = p[1]
            del p[:2]
            return True
        if 0xF1 <= b <= 0xFE or (mode != "normal" and (b == 0xFF or 0xE0 <= b <= 0xEE)):
            self._target = b - 0xF0 if b >= 0xF0 else b - 0xE0 + 16
            del p[:1]
            return True
        c = cmd.COMMANDS.get(b)
        if c is None:
            return self._skip(1)
        n = c.n_data
        if n < 0:  # CHANGE VALUE: length from the parameter
            if len(p) < 2:
                return False
            param = ex.PARAMETERS.get(p[1])
            if param is None or param.change_len is None:
                return self._skip(2)
            n = 1 + param.change_len
        if len(p) < 1 + n:
            return False
        data = bytes(p[1:1 + n])
        del p[:1 + n]
        target, self._target = self._target, None
        self._execute(c.name, b, data, target, t_s)
        return True

    def _skip(self, n: int) -> bool:
        self.error_code = 6  # Invalid RS232 Command
        self._target = None
        del self._pending[:n]
        return True

    def _unit(self, target: int | None) -> Unit | None:
        address = self.master if target is None else target
        unit = self.units.get(address)
        if unit is None or (target is not None and address not in self.configured):
            self.error_code = 13  # No FBB Command Response
            return None
        return unit

    def _execute(self, name: str, byte: int, data: bytes, target: int | None, t_s: float) -> None:
        unit = self._unit(target)
        if unit is None:
            return
        if name == "POINT":
            self.streaming = None
            tick = math.floor(t_s * self.measurement_rate_hz)  # the latest measurement
            self._send(self._records(target, tick / self.measurement_rate_hz, tick), t_s)
        elif name == "STREAM":
            self.streaming = unit.address
            self._tick = max(self._tick, math.floor(t_s * self.measurement_rate_hz) + 1)
        elif name == "STREAM STOP":
            self.streaming = None
        elif byte in cmd.FORMAT_OF_COMMAND:
            self.streaming = None
            unit.format = cmd.FORMAT_OF_COMMAND[byte]
        elif name in ("RUN", "SLEEP"):
            if unit.address != self.master:
                self.error_code = 7  # Not an FBB Master
            else:
                self.asleep = name == "SLEEP"
                self.streaming = None if self.asleep else self.streaming
        elif name == "EXAMINE VALUE":
            reply = params.examine_reply(self, unit, data[0])
            if reply is not None:
                self._send(reply, t_s)
        elif name == "CHANGE VALUE":
            params.apply_change(self, unit, data[0], data[1:])
        elif name == "HEMISPHERE":
            if data in cmd.HEMISPHERE_OF_CODE:
                unit.hemisphere = data
            else:
                self.error_code = 6
        elif byte in cmd.REPORT_RATE_OF_COMMAND:
            self.report_every = cmd.REPORT_RATE_OF_COMMAND[byte]
        elif name == "FBB RESET":
            for u in self.units.values():
                if u.address != self.master:
                    u.reset_settings()
                    self.frames[u.address] = OutputFrames()
        elif name == "NEXT TRANSMITTER":
            address, xmtr = data[0] >> 4, data[0] & 0x0F
            u = self.units.get(address)
            if u is None or not u.transmitter or xmtr != 0:
                self.error_code = 29  # Transmitter Not Accessible
            else:
                self.transmitter = (address, xmtr)
        elif name == "BUTTON MODE":
            unit.button_mode = data[0] & 1
        elif name == "BUTTON READ":
            self._send(bytes([self.button_state]), t_s)
        elif name == "METAL ERROR":
            self._send(b"\x00", t_s)
        elif name == "METAL":
            unit.metal = bool(data[0])
            unit.stored[name] = data
        elif name == "XOFF":
            self.xoff = True
        elif name == "XON":
            self.xoff = False
        elif name == "SYNC":
            self.crt_sync = data[0]
            if data[0] == 255:  # report the CRT pick-up's voltage and rate: none here
                self._send(bytes(4), t_s)
        else:
            self._set_frames(name, data, unit, t_s)

    def _set_frames(self, name: str, data: bytes, unit: Unit, t_s: float) -> None:
        """ANGLE ALIGN, REFERENCE FRAME, OFFSET, BORESIGHT (see :mod:`arreg.tracking.fob.output_frames`)."""
        frames = self.frames[unit.address]
        if name == "ANGLE ALIGN1":
            frames.set_align(angles_from_sincos(data))
        elif name == "ANGLE ALIGN2":
            frames.align_words = data
        elif name == "REFERENCE FRAME1":
            frames.set_reference(angles_from_sincos(data))
        elif name == "REFERENCE FRAME2":
            frames.reference_words = data
        elif name == "POSITION OFFSET":
            frames.offset_m = offset_from_words(data, self._full_scale_in(unit))
        elif name == "BORESIGHT":
            if unit.has_sensor and self.running(unit.address):  # the ERC has no orientation to zero
                tick = math.floor(t_s * self.measurement_rate_hz)
                frames.boresight(*self._sensor_pose(unit, tick / self.measurement_rate_hz))
        elif name == "BORESIGHT REMOVE":
            frames.boresight_remove()

    # --- device -> host ----------------------------------------------------------------

    def _full_scale_in(self, unit: Unit) -> float:
        if self.config.ert:
            return POSITION_FULL_SCALE_IN["ert"]
        return POSITION_FULL_SCALE_IN["scaling1" if unit.position_scaling else "standard"]

    def _poses(self, t_meas: float, birds: list[int], tick: int | None):
        """Reported poses for measurement ``tick``; a time-driven source is measured in blocks."""
        batch = getattr(self.source, "poses_at_times", None)
        if tick is None or batch is None:
            return self.source.poses_at(t_meas, birds)
        key = (tick, self.rate_count, tuple(birds))
        if key not in self._pose_cache:
            self._pose_cache.clear()
            ticks = tick + np.arange(STREAM_BLOCK)
            for k, poses in zip(ticks, batch(ticks / self.measurement_rate_hz, birds)):
                self._pose_cache[(int(k), self.rate_count, tuple(birds))] = poses
        return self._pose_cache[key]  # a POINT within one measurement period repeats it

    def _records(self, target: int | None, t_meas: float, tick: int | None = None) -> bytes:
        """POINT/STREAM output for a command addressed to ``target`` (None: the master)."""
        address = self.master if target is None else target
        group = self.group and address == self.master
        birds = self._sensors() if group else [address]
        if not birds or not all(self.units[b].has_sensor and self.running(b) for b in birds):
            self.error_code = 9 if not self.configured else 6
            return b""
        poses = self._poses(t_meas, birds, tick)
        out = bytearray()
        for b, (p, q) in zip(birds, poses):
            u = self.units[b]
            p, q = self.frames[b].apply(self._in_hemisphere(u, p), q)
            layout = Layout(u.format, group=group, button=bool(u.button_mode), metal=u.metal)
            out += encode_record(encode_pose(p, q, u.format, self._full_scale_in(u)), layout, address=b,
                                 button=self.button_state, metal=0)
        return bytes(out)

    @staticmethod
    def _in_hemisphere(unit: Unit, position_m):
        """The dipole's sign ambiguity resolved by the unit's HEMISPHERE."""
        axis, sign = HEMISPHERE_AXIS[cmd.HEMISPHERE_OF_CODE[unit.hemisphere]]
        return -np.asarray(position_m) if sign * position_m[axis] < 0 else position_m

    def _sensor_pose(self, unit: Unit, t_meas: float):
        """What the sensor measures at ``t_meas`` before the output frames (for BORESIGHT),
        asked of the source with the bird list the records use (group mode: all sensors)."""
        birds = self._sensors() if self.group else [unit.address]
        p, q = self.source.poses_at(t_meas, birds)[birds.index(unit.address)]
        return self._in_hemisphere(unit, p), q

    def _send(self, data: bytes, t_s: float) -> None:
        if not data or self.xoff:
            return
        data, t_ready = self.faults.apply(data, t_s)
        if not data:
            return
        start = max(t_ready, self._line_free_s)
        end = start + (len(data) * 10.0 / self.config.baud if self.config.baud else 0.0)
        self._line_free_s = end
        self._out.append((end, data))

    def advance(self, t_s: float) -> None:
        """Run the device up to ``t_s``: raise scheduled errors, emit due stream records."""
        for code in self.faults.due_errors(t_s):
            self.error_code = code
        rate = self.measurement_rate_hz
        while self.streaming is not None and self._tick / rate <= t_s:
            t_k = self._tick / rate
            if self._tick % self.report_every == 0:
                target = None if self.streaming == self.master else self.streaming
                self._send(self._records(target, t_k, self._tick), t_k)
            self._tick += 1
            if self.streaming is not None and not self._running_any():
                self.streaming = None

    def _running_any(self) -> bool:
        return bool(self._sensors())

    def next_output_time(self) -> float | None:
        """Earliest device time at which more output may appear (None: none scheduled)."""
        times = []
        if self._out:
            times.append(self._out[0][0])
        if self.streaming is not None:
            times.append(self._tick / self.measurement_rate_hz)
        return min(times) if times else None

    def output_until(self, t_s: float) -> bytes:
        """All bytes the device has finished sending by ``t_s``."""
        self.advance(t_s)
        out = bytearray()
        while self._out and self._out[0][0] <= t_s:
            out += self._out.popleft()[1]
        return bytes(out)
