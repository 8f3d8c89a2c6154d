"""The emulator driven with raw bytes through the in-process transport."""
import numpy as np
from numpy.testing import assert_allclose

from arreg.calib import rotations as rot
from arreg.tracking.fob import commands as cmd
from arreg.tracking.fob import examine as ex
from arreg.tracking.fob.faults import Faults
from arreg.tracking.fob.parser import StreamParser
from arreg.tracking.fob.records import Format, Layout, decode_pose
from arreg.tracking.fob.transport import InProcessSerial

from .conftest import head_emulator, pushed_port


def ask(port, data, n):
    port.reset_input_buffer()
    port.write(data)
    return port.read(n)


def configured_flock(birds=2, ert=True):
    port = pushed_port(birds=birds, ert=ert)
    port.write(cmd.auto_config(birds + int(ert)) + cmd.group_mode(True))
    return port


def test_power_up_defaults_standalone():
    port = pushed_port()
    assert ex.decode_model_id(ask(port, cmd.examine(15), 10)) == "6DFOB"
    status = ex.BirdStatus.from_reply(ask(port, cmd.examine(0), 2))
    assert status.master and status.running and status.format is Format.POSITION_ANGLES and not status.streaming
    assert len(ask(port, cmd.point(), 20)) == 12  # POSITION/ANGLES, no address byte


def test_unknown_command_and_parameter_set_error_6_and_are_skipped():
    port = pushed_port()
    port.write(b"\x01")
    assert ask(port, cmd.examine(10), 1) == b"\x06"
    assert ask(port, cmd.examine(10), 1) == b"\x00"  # cleared on read
    assert ask(port, cmd.examine(99), 5) == b""
    assert ask(port, cmd.examine(10), 1) == b"\x06"
    status = ex.BirdStatus.from_reply(ask(port, b"\x01" + cmd.examine(0), 2))
    assert status.error


def test_several_commands_in_one_write_and_commands_split_across_writes():
    port = pushed_port()
    reply = ask(port, cmd.examine(1) + cmd.examine(2) + cmd.set_format(Format.POSITION) + cmd.point(), 10)
    assert reply[:2] == b"\x03\x43" and ex.word(reply[2:4]) == 25 and len(reply) == 10
    port.write(b"O")
    assert port.read(1) == b""
    port.write(b"\x15")  # the parameter byte arrives in a later write
    assert port.read(1) == b"\x00"  # FBB address 0: standalone


def test_flock_waits_for_auto_config_then_reports_flock_status():
    port = pushed_port(birds=2, ert=True)
    assert ask(port, cmd.point(), 15) == b""
    assert ask(port, cmd.examine(10), 1) == bytes([9])  # Bird is Not Initialized
    port.write(cmd.auto_config(3))
    status = ask(port, cmd.examine(36), 14)
    assert len(status) == 14 and status[0] == 0xD1 and status[1] == status[2] == 0xE0 and status[3] == 0
    assert ex.decode_model_id(ask(port, cmd.for_bird(1, cmd.examine(15)), 10)) == "6DERC"
    assert ask(port, cmd.for_bird(3, cmd.examine(21)), 1) == b"\x03"
    assert ask(port, cmd.examine(50), 5)[1] == 0b1110  # units 1..3 configured


def test_auto_config_with_too_many_units_is_error_13():
    port = pushed_port(birds=2, ert=True)
    port.write(cmd.auto_config(5))
    assert ask(port, cmd.examine(10), 1) == bytes([13])


def test_group_mode_returns_each_bird_with_its_address_and_own_format():
    port = configured_flock()
    port.emulator.source.push(2, [0.3, 0.1, 0.6], rot.quat_from_euler_zyx(0.3, 0.1, 0.0))
    port.emulator.source.push(3, [0.2, 0.4, 0.9], rot.IDENTITY_WXYZ)
    port.write(cmd.for_bird(2, b"]") + cmd.for_bird(3, b"]"))
    data = ask(port, cmd.point(), 100)
    assert len(data) == 30 and data[14] == 2 and data[29] == 3
    batch = StreamParser(Layout(Format.POSITION_QUATERNION, group=True)).feed(data)
    pos, quat = decode_pose(batch.words, Format.POSITION_QUATERNION, 144.0)
    assert_allclose(pos, [[0.3, 0.1, 0.6], [0.2, 0.4, 0.9]], atol=3e-4)
    assert rot.angle_between_deg(quat[0], rot.quat_from_euler_zyx(0.3, 0.1, 0.0)) < 0.05
    port.write(cmd.for_bird(3, b"V"))  # bird 3 alone to POSITION
    assert len(ask(port, cmd.point(), 100)) == 15 + 7


def test_rs232_to_fbb_point_without_group_mode_and_addressing_unknown_bird():
    port = pushed_port(birds=2, ert=True)
    port.write(cmd.auto_config(3))
    assert len(ask(port, cmd.for_bird(3, cmd.point()), 100)) == 12
    assert ask(port, cmd.point(), 100) == b""  # the ERC has no sensor
    assert ask(port, cmd.for_bird(9, cmd.point()) + cmd.examine(10), 100) == bytes([13])


def test_hemisphere_mirrors_a_receiver_on_the_wrong_side():
    port = pushed_port()
    port.write(b"]")
    port.emulator.source.push(0, [0.2, 0.1, -0.5], rot.IDENTITY_WXYZ)  # above the transmitter (Z down)
    for name, sign in (("upper", 1), ("lower", -1)):
        port.write(cmd.hemisphere(name))
        pos, _ = decode_pose(StreamParser(Layout(Format.POSITION_QUATERNION)).feed(ask(port, cmd.point(), 14)).words,
                             Format.POSITION_QUATERNION, 36.0)
        assert_allclose(pos[0], sign * np.array([0.2, 0.1, -0.5]), atol=3e-4)
    assert ask(port, cmd.examine(22), 2) == cmd.HEMISPHERES["lower"]


def test_position_scaling_72_inches_but_never_with_the_ert():
    port = pushed_port()
    port.emulator.source.push(0, [1.5, 0, 0.1], rot.IDENTITY_WXYZ)
    port.write(cmd.set_format(Format.POSITION) + cmd.change(3, b"\x01\x00"))
    words = StreamParser(Layout(Format.POSITION)).feed(ask(port, cmd.point(), 6)).words
    assert_allclose(decode_pose(words, Format.POSITION, 72.0)[0][0], [1.5, 0, 0.1], atol=1e-3)
    ert = configured_flock(birds=1)
    ert.write(cmd.for_bird(2, cmd.change(3, b"\x01\x00")))
    assert ask(ert, cmd.for_bird(2, cmd.examine(3)), 2) == b"\x00\x00"  # answers 36 in; output stays 144 in


def test_stream_has_no_gaps_honours_report_rate_and_stops():
    emu = head_emulator()
    port = InProcessSerial(emu, timeout=5.0)  # pyserial semantics: the timeout bounds the whole read
    port.write(cmd.set_format(Format.POSITION_QUATERNION) + cmd.stream())
    t0 = port.monotonic()
    data = port.read(14 * 200)
    assert len(data) == 14 * 200
    elapsed = port.monotonic() - t0
    assert_allclose(200 / elapsed, emu.measurement_rate_hz, rtol=0.01)
    port.write(cmd.report_rate(8))
    t0 = port.monotonic()
    port.read(14 * 20)
    assert_allclose(20 / (port.monotonic() - t0), emu.measurement_rate_hz / 8, rtol=0.05)
    assert ask(port, cmd.examine(29), 1) == b"\x08"
    port.write(cmd.stream_stop())
    port.reset_input_buffer()
    port.timeout = 0.1
    assert port.read(14) == b""


def test_sleep_stops_output_and_run_resumes():
    port = pushed_port()
    port.write(cmd.sleep())
    assert ask(port, cmd.point(), 14) == b""
    assert ex.BirdStatus.from_reply(ask(port, cmd.examine(0), 2)).sleeping
    port.write(cmd.run())
    assert len(ask(port, cmd.point(), 12)) == 12


def test_measurement_rate_change_and_examine():
    port = pushed_port()
    port.write(cmd.change(7, ex.to_reply_word(50 * 256)))
    assert abs(ex.word(ask(port, cmd.examine(7), 2)) / 256 - 50) < 0.5
    count = ex.word(ask(port, cmd.examine(6), 2))
    assert abs(ex.measurement_rate_hz(count, 25) - 50) < 0.5
    port.write(cmd.change(7, ex.to_reply_word(500 * 256 & 0xFFFF)))
    assert ask(port, cmd.examine(10), 1) == b"\x06"


def test_remaining_commands_are_accepted():
    port = configured_flock()
    port.write(cmd.command("POSITION OFFSET", bytes(6)) + cmd.command("BORESIGHT") + cmd.command("SYNC", b"\x00")
               + cmd.command("ANGLE ALIGN2", bytes(6)) + cmd.command("REFERENCE FRAME1", bytes(12))
               + cmd.command("METAL", b"\x01\x00") + cmd.next_transmitter(1, 0) + cmd.command("FBB RESET"))
    assert ask(port, cmd.examine(10), 1) == b"\x00"
    assert ask(port, cmd.command("BUTTON READ"), 1) == b"\x00"
    port.write(cmd.for_bird(2, cmd.command("BUTTON MODE", b"\x01")) + cmd.for_bird(3, cmd.command("BUTTON MODE", b"\x01")))
    assert len(ask(port, cmd.point(), 100)) == 2 * (12 + 2)  # POSITION/ANGLES after FBB RESET... + button + address
    port.write(cmd.command("XOFF"))
    assert ask(port, cmd.point(), 100) == b""
    assert port.emulator.transmitter == (1, 0)
    port.write(cmd.command("XON") + cmd.next_transmitter(2, 0))
    assert ask(port, cmd.examine(10), 1) == bytes([29])


def test_faults_drop_corrupt_stall_and_error_code():
    faults = Faults(drop_prob=0.05, corrupt_prob=0.05, seed=1)
    emu = head_emulator(faults=faults)
    port = InProcessSerial(emu, timeout=10.0)
    port.write(b"]@")
    parser = StreamParser(Layout(Format.POSITION_QUATERNION))
    parser.feed(port.read(14 * 300))
    assert 100 < parser.records < 300 and parser.resyncs > 10  # exact framing: a hit record is lost whole
    faults.drop_prob = faults.corrupt_prob = 0.0
    faults.stall(port.monotonic(), 1.0)
    t0 = port.monotonic()
    port.timeout = 5.0
    port.read(14)
    assert port.monotonic() - t0 >= 0.99
    faults.error(port.monotonic() + 0.5, 32)
    port.write(b"?")
    port.read(100)
    assert ask(port, cmd.examine(10), 1) == bytes([32])


def test_rts_pulse_power_cycles_the_device():
    port = pushed_port()
    port.write(cmd.group_mode(True) + b"\x01")
    port.rts = True
    port.rts = False
    assert ask(port, cmd.examine(10) + cmd.examine(35), 2) == b"\x00\x00"


def test_expanded_and_super_expanded_addressing():
    port = pushed_port(birds=20, ert=False, addressing="expanded")
    port.write(cmd.auto_config(20))
    assert ask(port, cmd.for_bird(17, cmd.examine(21), "expanded"), 1) == bytes([17])
    assert ask(port, b"\xe1" + cmd.examine(21), 1) == bytes([17])  # 0xE0 + (17 - 16)
    assert len(ask(port, cmd.examine(36), 40)) == 30
    normal = configured_flock()
    assert ask(normal, b"\xe1" + cmd.examine(10), 1) == b"\x06"  # E1 means nothing in normal mode
    big = pushed_port(birds=40, ert=True, addressing="super-expanded")
    big.write(cmd.auto_config(41))
    assert ask(big, cmd.for_bird(40, cmd.examine(21), "super-expanded"), 1) == bytes([40])
    assert len(ask(big, cmd.examine(36), 200)) == 126


def test_button_and_metal_bytes_follow_the_record_before_the_address():
    port = configured_flock(birds=1)
    port.emulator.button_state = 0x10
    port.write(cmd.for_bird(2, b"]" + b"\xf2M\x01" + b"\xf2s\x01\x00"))
    data = ask(port, cmd.point(), 100)
    assert len(data) == 14 + 3 and list(data[14:]) == [0x10, 0, 2]
    batch = StreamParser(Layout(Format.POSITION_QUATERNION, group=True, button=True, metal=True)).feed(data)
    assert list(batch.button) == [0x10] and list(batch.metal) == [0] and list(batch.address) == [2]
    assert ask(port, cmd.command("BUTTON READ"), 1) == b"\x10"
