import pytest

from arreg.tracking.fob import commands as cmd
from arreg.tracking.fob import examine as ex
from arreg.tracking.fob.records import Format


def test_single_byte_commands_match_the_fact_sheet():
    assert (cmd.point(), cmd.stream(), cmd.stream_stop(), cmd.run(), cmd.sleep()) == (b"B", b"@", b"?", b"F", b"G")
    assert cmd.set_format(Format.POSITION_QUATERNION) == b"]" and cmd.set_format(Format.QUATERNION) == b"\\"
    assert [cmd.report_rate(n) for n in (1, 2, 8, 32)] == [b"Q", b"R", b"S", b"T"]
    assert cmd.command("FBB RESET") == b"/"


def test_rs232_to_fbb_prefixes_for_every_addressing_mode():
    assert cmd.to_fbb(1) == b"\xf1" and cmd.to_fbb(14) == b"\xfe"
    assert cmd.to_fbb(15, "expanded") == b"\xff" and cmd.to_fbb(16, "expanded") == b"\xe0"
    assert cmd.to_fbb(30, "expanded") == b"\xee"
    assert cmd.to_fbb(100, "super-expanded") == b"\xa0\x64"
    assert cmd.for_bird(2, cmd.point()) == b"\xf2B" and cmd.for_bird(0, cmd.point()) == b"B"
    with pytest.raises(ValueError, match="out of range 1..14"):
        cmd.to_fbb(15)


def test_change_and_examine_carry_the_parameters_data_length():
    assert cmd.examine(36) == b"O\x24"
    assert cmd.auto_config(3) == b"P\x32\x03"
    assert cmd.group_mode(True) == b"P\x23\x01"
    assert cmd.change(6, b"\x10\x27") == b"P\x06\x10\x27"
    with pytest.raises(ValueError, match="takes 2 data bytes"):
        cmd.change(6, b"\x01")
    with pytest.raises(ValueError, match="cannot be changed"):
        cmd.change(15, b"x" * 10)


def test_hemisphere_codes_and_next_transmitter():
    assert cmd.hemisphere("lower") == b"L\x0c\x00" and cmd.hemisphere("aft") == b"L\x00\x01"
    assert cmd.next_transmitter(1, 0) == b"0\x10"
    with pytest.raises(ValueError, match="hemisphere must be"):
        cmd.hemisphere("down")


def test_command_data_lengths_are_checked():
    with pytest.raises(ValueError, match="takes 6 data bytes"):
        cmd.command("POSITION OFFSET", b"\x00")


def test_examine_decoders():
    s = ex.BirdStatus(True, True, False, True, False, Format.POSITION_QUATERNION, True)
    assert ex.BirdStatus.from_reply(s.to_reply()) == s
    assert s.to_reply()[1] & 0x80  # the master bit lives in bit 7 of the high byte
    assert ex.decode_revision(b"\x03\x43") == "3.67"
    assert ex.decode_model_id(b"6DERC     ") == "6DERC"
    units = ex.decode_flock_status(bytes([0xD1, 0xE0]) + bytes(12))
    assert units[0].ert and units[0].transmitters == 1 and not units[0].has_sensor
    assert units[1].has_sensor and units[1].running and not units[2].accessible
    assert ex.error_text(6) == "Invalid RS232 Command" and "unknown" in ex.error_text(99)
    count = ex.count_for_rate(103.3, 25)
    assert abs(ex.measurement_rate_hz(count, 25) - 103.3) < 0.05


def test_alignment_sync_and_transmitter_data_lengths_match_ascensions_cbird():
    lengths = {name: cmd.BY_NAME[name].n_data for name in
               ("ANGLE ALIGN1", "ANGLE ALIGN2", "REFERENCE FRAME1", "REFERENCE FRAME2", "SYNC", "NEXT TRANSMITTER",
                "POSITION OFFSET")}
    assert lengths == {"ANGLE ALIGN1": 12, "ANGLE ALIGN2": 6, "REFERENCE FRAME1": 12, "REFERENCE FRAME2": 6,
                       "SYNC": 1, "NEXT TRANSMITTER": 1, "POSITION OFFSET": 6}
    assert [cmd.BY_NAME[n].byte for n in ("ANGLE ALIGN1", "ANGLE ALIGN2", "REFERENCE FRAME1", "REFERENCE FRAME2")] \
        == [ord("J"), ord("q"), ord("H"), ord("r")]
    # CHANGE data bytes per parameter (CBIRD's command sizes minus 'P' and the parameter byte)
    assert {n: ex.PARAMETERS[n].change_len for n in (3, 5, 17, 22, 23, 24, 33, 35, 50)} == \
        {3: 2, 5: 14, 17: 1, 22: 2, 23: 6, 24: 6, 33: 5, 35: 1, 50: 1}
