"""ANGLE ALIGN, REFERENCE FRAME, OFFSET, BORESIGHT and SYNC against an independent computation.

Expected poses are built with rotation matrices from calib/rotations.py (``R`` maps receiver
into transmitter coordinates), not with the emulator's quaternion algebra.
"""
import struct

import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.calib import rotations as rot
from arreg.tracking.fob import commands as cmd
from arreg.tracking.fob import examine as ex
from arreg.tracking.fob.parser import StreamParser
from arreg.tracking.fob.records import Format, Layout, decode_pose

from .conftest import pushed_port

DEG = np.pi / 180
FULL_SCALE_IN = 36.0  # standalone unit, POSITION SCALING 0
TOL_DEG = 0.1  # a few 14-bit steps of the quaternion words


def angle_words(az_deg, el_deg, roll_deg) -> bytes:
    """Command data as a host writes it: signed words, 180 degrees full scale, low byte first."""
    return struct.pack("<3h", *(round(a / 180 * 32768) for a in (az_deg, el_deg, roll_deg)))


def sincos_words(az_deg, el_deg, roll_deg) -> bytes:
    values = []
    for a in (az_deg, el_deg, roll_deg):
        values += [np.sin(a * DEG), np.cos(a * DEG)]
    return struct.pack("<6h", *(min(round(v * 32768), 32767) for v in values))


def matrix(az_deg, el_deg, roll_deg) -> np.ndarray:
    return rot.matrix_from_quat(rot.quat_from_euler_zyx(az_deg * DEG, el_deg * DEG, roll_deg * DEG))


def read_pose(port):
    port.reset_input_buffer()
    port.write(cmd.point())
    batch = StreamParser(Layout(Format.POSITION_QUATERNION)).feed(port.read(14))
    pos, quat = decode_pose(batch.words, Format.POSITION_QUATERNION, FULL_SCALE_IN)
    return pos[0], rot.matrix_from_quat(quat[0])


def rotation_error_deg(r_a, r_b) -> float:
    return float(rot.angle_between_deg(rot.quat_from_matrix(r_a), rot.quat_from_matrix(r_b)))


@pytest.fixture
def bird():
    """A standalone bird in POSITION/QUATERNION at a random pose in the lower hemisphere."""
    rng = np.random.default_rng(7)
    port = pushed_port()
    p = np.array([0.3, -0.2, 0.4]) + rng.uniform(-0.05, 0.05, 3)
    angles = (37.0, -21.0, 64.0)
    port.emulator.source.push(0, p, rot.quat_from_euler_zyx(*(a * DEG for a in angles)))
    port.write(cmd.set_format(Format.POSITION_QUATERNION) + cmd.hemisphere("lower"))
    return port, p, matrix(*angles)


def test_angle_align_rotates_the_sensor_axes_and_leaves_position(bird):
    port, p, r_true = bird
    align = (10.0, 20.0, -30.0)
    port.write(cmd.command("ANGLE ALIGN2", angle_words(*align)))
    pos, r_out = read_pose(port)
    assert rotation_error_deg(r_out, r_true @ matrix(*align).T) < TOL_DEG
    assert_allclose(pos, p, atol=2e-4)
    assert ask(port, cmd.examine(23), 6) == angle_words(*align)  # EXAMINE returns what was set
    # the manual's example: a sensor resting at (A, E, R) reads zero after ANGLE ALIGN (A, E, R)
    port.write(cmd.command("ANGLE ALIGN2", angle_words(37.0, -21.0, 64.0)))
    assert rotation_error_deg(read_pose(port)[1], np.eye(3)) < TOL_DEG


def test_angle_align1_sines_and_cosines_equal_align2_and_change_23(bird):
    port, _, r_true = bird
    align = (-50.0, 15.0, 100.0)
    expected = r_true @ matrix(*align).T
    for command in (cmd.command("ANGLE ALIGN1", sincos_words(*align)), cmd.change(23, angle_words(*align))):
        port.write(cmd.command("ANGLE ALIGN2", bytes(6)))
        assert rotation_error_deg(read_pose(port)[1], r_true) < TOL_DEG
        port.write(command)
        assert rotation_error_deg(read_pose(port)[1], expected) < TOL_DEG


def test_reference_frame_rotates_orientation_and_with_xyz_reference_frame_position(bird):
    port, p, r_true = bird
    ref = (30.0, 10.0, -5.0)
    r_ref = matrix(*ref)
    port.write(cmd.command("REFERENCE FRAME2", angle_words(*ref)))
    pos, r_out = read_pose(port)
    assert rotation_error_deg(r_out, r_ref.T @ r_true) < TOL_DEG
    assert_allclose(pos, p, atol=2e-4)  # XYZ REFERENCE FRAME 0: position stays in the transmitter frame
    assert ask(port, cmd.examine(24) + cmd.examine(17), 7) == angle_words(*ref) + b"\x00"
    port.write(cmd.change(17, b"\x01"))
    pos, r_out = read_pose(port)
    assert_allclose(pos, r_ref.T @ p, atol=2e-4)
    assert rotation_error_deg(r_out, r_ref.T @ r_true) < TOL_DEG
    assert ask(port, cmd.examine(17), 1) == b"\x01"
    port.write(cmd.command("REFERENCE FRAME1", sincos_words(*ref)))  # the same frame given as sines/cosines
    assert rotation_error_deg(read_pose(port)[1], r_ref.T @ r_true) < TOL_DEG


def test_offset_reports_a_point_fixed_in_the_sensor_frame(bird):
    port, p, r_true = bird
    offset_in = np.array([5.4, -2.1, 1.3])  # the manual's example, inches at 36 in full scale
    words = np.round(offset_in * 32768 / FULL_SCALE_IN).astype(int)
    assert list(words) == [4915, -1911, 1183]
    port.write(cmd.command("POSITION OFFSET", struct.pack("<3h", *words)))
    pos, r_out = read_pose(port)
    assert_allclose(pos, p + r_true @ (offset_in * 0.0254), atol=3e-4)
    assert rotation_error_deg(r_out, r_true) < TOL_DEG  # orientation unchanged


def test_boresight_zeroes_the_current_orientation_until_removed(bird):
    port, p, r0 = bird
    port.write(cmd.command("BORESIGHT"))
    assert rotation_error_deg(read_pose(port)[1], np.eye(3)) < TOL_DEG
    r1 = matrix(-80.0, 5.0, 12.0)
    port.emulator.source.push(0, p, rot.quat_from_matrix(r1))
    assert rotation_error_deg(read_pose(port)[1], r1 @ r0.T) < TOL_DEG
    port.write(cmd.command("BORESIGHT REMOVE"))
    assert rotation_error_deg(read_pose(port)[1], r1) < TOL_DEG


def test_fbb_reset_clears_a_slaves_frames_and_power_up_clears_all():
    port = pushed_port(birds=2, ert=True)
    port.write(cmd.auto_config(3) + cmd.for_bird(2, cmd.command("ANGLE ALIGN2", angle_words(10, 0, 0))))
    assert ask(port, cmd.for_bird(2, cmd.examine(23)), 6) == angle_words(10, 0, 0)
    port.write(cmd.command("FBB RESET"))
    assert ask(port, cmd.for_bird(2, cmd.examine(23)), 6) == bytes(6)


def test_sync_is_accepted_shown_in_the_status_and_mode_255_answers_4_bytes():
    port = pushed_port()
    assert not ex.BirdStatus.from_reply(ask(port, cmd.examine(0), 2)).crt_sync
    port.write(cmd.command("SYNC", b"\x01"))
    assert ex.BirdStatus.from_reply(ask(port, cmd.examine(0), 2)).crt_sync
    assert ask(port, cmd.command("SYNC", b"\xff"), 10) == bytes(4)
    assert ask(port, cmd.examine(10), 1) == b"\x00"


def test_change_data_lengths_keep_the_stream_framed_and_examine_returns_the_data():
    port = pushed_port()
    alpha = bytes(range(1, 15))  # DC filter alpha min: 7 words
    reply = ask(port, cmd.change(5, alpha) + cmd.change(4, b"\x05\x00") + cmd.examine(5) + cmd.examine(4)
                + cmd.examine(1), 30)
    assert reply == alpha + b"\x05\x00" + b"\x03\x43"
    assert ask(port, cmd.examine(10), 1) == b"\x00"
    with pytest.raises(ValueError, match="cannot be changed"):
        cmd.change(21, b"\x02")  # the FBB address is a DIP switch


def test_examine_reply_lengths_follow_the_addressing_mode():
    assert [ex.reply_length(n) for n in (5, 23, 33, 36, 50)] == [14, 6, 5, 14, 5]
    assert [ex.reply_length(n, "expanded") for n in (33, 36, 50)] == [7, 30, 7]
    port = pushed_port(birds=20, ert=False, addressing="expanded")
    port.write(cmd.auto_config(20))
    reply = ask(port, cmd.examine(50), 20)
    assert len(reply) == 7 and int.from_bytes(reply[1:5], "little") == sum(1 << a for a in range(1, 21))


def test_error_texts_checked_against_public_drivers():
    assert ex.error_text(32) == "Sensor Saturated"
    assert ex.error_text(5) == "Bird Sensor Calibration Data Corrupt or Not Connected"
    assert ex.error_text(30) == "Extended Range Transmitter Not Attached"


def ask(port, data, n):
    port.reset_input_buffer()
    port.write(data)
    return port.read(n)
