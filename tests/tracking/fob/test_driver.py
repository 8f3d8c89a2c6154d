"""The driver against the emulator through the in-process transport (same code path as a real port)."""
import logging

import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.calib import rotations as rot
from arreg.calib.errors import InputError
from arreg.tracking.fob import commands as cmd
from arreg.tracking.fob import scaling
from arreg.tracking.fob.driver import AUTOCONFIG_MIN_S, FobConfig, FobDeviceError, FobDriver, FobError
from arreg.tracking.fob.faults import Faults
from arreg.tracking.fob.records import Format
from arreg.tracking.fob.transport import InProcessSerial
from arreg.tracking.readings import TrackerReadings

from .conftest import fast_config, head_emulator, pushed_port

STEP_M = scaling.step(144.0) * scaling.INCH_M


class Spy(InProcessSerial):
    """Records every byte the host writes."""

    def __init__(self, *a, **kw):
        super().__init__(*a, **kw)
        self.sent = bytearray()

    def write(self, data):
        self.sent += data
        return super().write(data)


def test_round_trip_gives_back_the_pushed_pose_standalone_and_flock():
    for birds, ert, fs in ((1, False, 36.0), (2, True, 144.0)):
        port = pushed_port(birds=birds, ert=ert)
        fob = FobDriver(port, fast_config(birds=birds, ert=ert))
        fob.initialize()
        q = rot.quat_from_euler_zyx(0.4, -0.3, 0.2)
        for a in fob.config.addresses:
            port.emulator.source.push(a, [0.3, 0.05 * a, 0.4], q)
        readings = fob.point()
        assert readings.bird.tolist() == fob.config.addresses
        for i, bird in enumerate(readings.bird):
            assert_allclose(readings.position_m[i], [0.3, 0.05 * bird, 0.4], atol=scaling.step(fs) * 0.0254 / 2 + 1e-12)
            assert rot.angle_between_deg(readings.quat_wxyz[i], q) < 0.03
            assert readings.pose(i).name == "receiver2transmitter"
        fob.close()


def test_start_up_bytes_for_an_ert_flock_and_no_position_scaling():
    emu = pushed_port(birds=2, ert=True).emulator
    port = Spy(emu, timeout=0.1)
    FobDriver(port, fast_config(birds=2, ert=True)).initialize()
    sent = bytes(port.sent)
    assert sent.startswith(b"FB") and b"P\x32\x03" in sent and b"P\x23\x01" in sent  # RUN, POINT, AUTO-CONFIG, GROUP MODE
    assert b"\xf2]\xf2L\x0c\x00\xf3]\xf3L\x0c\x00" in sent
    assert b"P\x03" not in sent  # never POSITION SCALING with the ERT
    with pytest.raises(ValueError, match="not for an ERT"):
        fast_config(ert=True, long_range_72in=True)


def test_as_is_quaternion_option_reads_the_conjugate():
    port = pushed_port()
    fob = FobDriver(port, fast_config(quaternion="as-is"))
    fob.initialize()
    q = rot.quat_from_euler_zyx(0.4, 0.0, 0.0)
    port.emulator.source.push(0, [0.3, 0.0, 0.4], q)
    assert rot.angle_between_deg(fob.point().quat_wxyz[0], rot.quat_conjugate(q)) < 0.03


def test_stream_timestamps_are_monotonic_and_follow_the_measurement_rate():
    emu = head_emulator(birds=2, ert=True)
    fob = FobDriver(InProcessSerial(emu, timeout=0.1), fast_config(birds=2, ert=True))
    fob.initialize()
    readings = TrackerReadings.concat(fob.readings(400))
    t = readings.t_host_s[::2]
    assert np.all(np.diff(t) > 0)
    assert_allclose(np.median(np.diff(t)), 1 / emu.measurement_rate_hz, rtol=0.01)
    assert set(readings.birds()) == {2, 3} and fob.parser.resyncs == 0


def test_stream_yields_a_batch_per_read_and_cuts_the_last_to_count():
    """Each read of the port is one batch (here one group: its readings share the read's time); exactly
    ``count`` readings come out, however the reads fall."""
    emu = head_emulator(birds=2, ert=True)
    fob = FobDriver(InProcessSerial(emu, timeout=0.1), fast_config(birds=2, ert=True))
    fob.initialize()
    batches = list(fob.readings(7))
    assert all(isinstance(b, TrackerReadings) and len(b) for b in batches)
    assert sum(len(b) for b in batches) == 7 and len(batches[-1]) <= 2
    assert all(np.all(b.t_host_s == b.t_host_s[0]) for b in batches)
    assert TrackerReadings.concat(batches).bird.tolist() == [2, 3, 2, 3, 2, 3, 2]
    point = fob.point()
    assert isinstance(point, TrackerReadings) and point.bird.tolist() == [2, 3]
    assert np.allclose(np.linalg.norm(point.quat_wxyz, axis=1), 1.0, atol=1e-12)  # normalised by the decoder


def test_info_decodes_every_unit():
    fob = FobDriver(pushed_port(birds=1, ert=True), fast_config(ert=True))
    fob.initialize()
    info = fob.info()
    assert [u["model_id"] for u in info.units] == ["6DERC", "6DFOB"]
    assert info.units[0]["status"]["master"] and info.units[1]["revision"] == "3.67"
    assert abs(info.units[1]["measurement_rate_hz"] - 103.3) < 0.1
    assert [u.address for u in info.flock] == [1, 2] and info.flock[0].ert


class Mute:
    """A port with nothing on the other end."""

    timeout = 0.1
    rts = False

    def write(self, data):
        return len(data)

    def read(self, n):
        return b""

    def flush(self):
        pass

    def reset_input_buffer(self):
        pass

    def close(self):
        pass


def test_timeout_names_the_command():
    fob = FobDriver(Mute(), fast_config(rts_reset=False, reply_timeout_s=0.05))
    with pytest.raises(FobError, match=r"no reply to EXAMINE error code \(param 10\) within 0.05 s"):
        fob.initialize()


def test_wrong_reply_length_is_reported():
    class Short(Mute):
        replies = [b"6D"]

        def read(self, n):
            return self.replies.pop() if self.replies else b""

    fob = FobDriver(Short(), fast_config(reply_timeout_s=0.05))
    with pytest.raises(FobError, match="EXAMINE model id .*expected 10 reply bytes, got"):
        fob.examine(15)


def test_device_error_code_is_decoded_to_the_manual_text():
    class Failing(InProcessSerial):
        def write(self, data):  # the ERT "falls off" once the flock is configured
            if data == b"P\x23\x01":
                self.emulator.set_error(30)
            return super().write(data)

    port = Failing(pushed_port(birds=2, ert=True).emulator, timeout=0.1)
    with pytest.raises(FobDeviceError, match="start-up: device error 30: Extended Range Transmitter Not Attached"):
        FobDriver(port, fast_config(birds=2, ert=True)).initialize()


def test_wrong_unit_count_fails_on_flock_status():
    port = pushed_port(birds=1, ert=True)
    with pytest.raises(FobDeviceError, match=r"AUTO-CONFIG \(3 units\): device error 13: No FBB Command Response"):
        FobDriver(port, fast_config(birds=2, ert=True)).initialize()


def test_missing_port_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="no such serial port"):
        FobDriver(str(tmp_path / "ttyUSB9"))


def test_stall_triggers_reinitialisation_and_the_stream_continues(caplog):
    faults = Faults()
    emu = head_emulator(faults=faults)
    fob = FobDriver(InProcessSerial(emu, timeout=0.1), fast_config())
    fob.initialize()
    faults.stall(1.0, 3.0)
    with caplog.at_level(logging.WARNING, logger="arreg.tracking.fob.driver"):
        readings = TrackerReadings.concat(fob.readings(500))
    assert len(readings) == 500 and fob.reinitialisations >= 1
    assert "no record for 2.0 s; re-initialising" in caplog.text
    t = readings.t_host_s
    assert np.max(np.diff(t)) >= 2.0 and t[-1] > 4.0


def test_repeated_sync_loss_triggers_reinitialisation(caplog):
    """The device starts sending another format (e.g. a glitch reset its settings): every
    record is the wrong length, sync is lost at every record, and re-initialising fixes it."""
    emu = head_emulator()
    fob = FobDriver(InProcessSerial(emu, timeout=0.1), fast_config(format=Format.POSITION_QUATERNION))
    fob.initialize()
    with caplog.at_level(logging.WARNING, logger="arreg.tracking.fob.driver"):
        n = 0
        for batch in fob.readings(300):
            n += len(batch)
            if n - len(batch) < 100 <= n:  # the batch that brought the 100th reading
                emu.units[emu.master].format = Format.POSITION_ANGLES  # 12-byte records, not 14
    assert n == 300 and fob.reinitialisations == 1
    assert "bytes and no good record; re-initialising" in caplog.text
    kinds = [e.kind for e in fob.events]
    assert "sync-loss" in kinds and "stall" not in kinds
    event = next(e for e in fob.events if e.kind == "sync-loss")
    assert event.t_s - event.last_record_t_s < 0.15  # ten records' worth of bytes at ~100 Hz
    assert 0 < event.gap_s < 0.5


def test_light_byte_loss_resyncs_without_reinitialising():
    """1 % of bytes lost: the parser finds the next record itself; reported, no restart."""
    faults = Faults(seed=4)
    emu = head_emulator(faults=faults)
    fob = FobDriver(InProcessSerial(emu, timeout=0.1), fast_config())
    fob.initialize()
    faults.drop_prob = 0.01
    readings = TrackerReadings.concat(fob.readings(1000))
    assert fob.reinitialisations == 0 and fob.parser.resyncs > 20
    resync_events = [e for e in fob.events if e.kind == "resync"]
    assert resync_events and sum(e.attempts for e in resync_events) == fob.parser.resyncs
    assert all(e.gap_s is not None and e.gap_s < 0.1 for e in resync_events)
    health = fob.health()
    assert health["resyncs"] == fob.parser.resyncs and len(health["events"]) == len(fob.events)
    assert len(readings) == 1000


def test_driver_with_expanded_addressing_and_button_mode():
    port = pushed_port(birds=17, addressing="expanded")
    fob = FobDriver(port, fast_config(birds=17, addressing="expanded", button=True))
    fob.initialize()
    port.emulator.button_state = 1
    readings = fob.point()
    assert readings.bird.tolist() == list(range(1, 18)) and set(readings.button.tolist()) == {1}
    assert len(fob.info().flock) == 17
    with pytest.raises(ValueError, match="out of range 1..14"):
        fast_config(birds=15)


def test_report_rate_slows_the_stream():
    emu = head_emulator()
    fob = FobDriver(InProcessSerial(emu, timeout=0.1), fast_config(report_rate=8))
    fob.initialize()
    t = TrackerReadings.concat(fob.readings(20)).t_host_s
    assert_allclose(np.median(np.diff(t)), 8 / emu.measurement_rate_hz, rtol=0.02)


def _auto_config(port, config: FobConfig) -> FobDriver:
    """A driver that has just sent AUTO-CONFIG for ``config`` (its birds plus the ERC)."""
    fob = FobDriver(port, config)
    fob.send(cmd.auto_config(config.birds + int(config.ert)))
    return fob


def test_autoconfig_wait_is_the_manuals_minimum_on_the_emulator():
    port = pushed_port(birds=2, ert=True)
    t0 = port.monotonic()
    wait = _auto_config(port, FobConfig(birds=2, ert=True, rts_reset=False)).wait_until_running()
    assert AUTOCONFIG_MIN_S - 1e-9 <= wait <= AUTOCONFIG_MIN_S + 0.2  # (simulated clock: float sums)
    assert port.monotonic() - t0 < 1.0
    assert sorted(port.emulator.configured) == [1, 2, 3]


def test_autoconfig_wait_gives_up_at_the_bound():
    port = pushed_port(birds=2, ert=True)  # asking for a third bird the flock does not have
    t0 = port.monotonic()
    with pytest.raises(FobError, match=r"units \[1, 2, 3, 4\] not all running after 3 s"):
        _auto_config(port, FobConfig(birds=3, ert=True, rts_reset=False)).wait_until_running(bound_s=3.0)
    assert 3.0 <= port.monotonic() - t0 < 3.5


def test_a_second_session_wakes_the_flock_the_first_put_to_sleep_without_rts():
    """close() puts the flock to SLEEP; where RTS cannot reset it (a pty, an adapter without
    RTS) the next session's start-up must wake it with RUN, or POINT fails with error 6."""
    port = pushed_port()
    for _ in range(2):
        fob = FobDriver(port, fast_config(rts_reset=False))
        fob.initialize()
        assert len(fob.point()) == 1
        fob.close()
        port.is_open = True  # the same device, opened again by the next host
