"""Framing: good messages out whatever the chunking; garbage dropped, counted, and the stream resyncs."""
import math
import struct

import numpy as np
import pyigtl
import pytest

from arreg.tracking.igtl.bodies import position_content, rigid, transform_content
from arreg.tracking.igtl.wire import HEADER, MessageReader, crc64, pack_message, sender_seconds
from tests.igtl_servers import position_bytes, transform_bytes

MATRIX = np.array([[0, -1, 0, 10.5], [1, 0, 0, -20.25], [0, 0, 1, 300.0], [0, 0, 0, 1]])


def _stream(n=5, device="Probe"):
    return [transform_bytes(device, MATRIX, 1.7e9 + i) for i in range(n)]


def test_crc_is_crc64_ecma182():
    assert crc64(b"123456789") == 0x6C40DF5F0B497347  # the CRC-64/ECMA-182 check value


def test_messages_come_out_whole_however_the_bytes_are_split():
    data = b"".join(_stream(5))
    for chunk in (1, 7, 58, 106, len(data)):
        reader = MessageReader()
        got = [m for i in range(0, len(data), chunk) for m in reader.feed(data[i:i + chunk])]
        assert [m.device for m in got] == ["Probe"] * 5 and reader.messages == 5
        assert [m.t_sender_s for m in got] == pytest.approx([1.7e9 + i for i in range(5)], abs=1e-6)
        assert sum(reader.dropped.values()) == 0 and reader.garbage_bytes == 0


def test_transform_body_is_column_major_and_matches_pyigtl():
    (m,) = MessageReader().feed(_stream(1)[0])
    r, t = transform_content(m.content)
    np.testing.assert_array_equal(r, MATRIX[:3, :3])
    np.testing.assert_array_equal(t, MATRIX[:3, 3])
    reference = pyigtl.TransformMessage()
    reference.unpack(pyigtl.MessageBase.parse_header(_stream(1)[0][:58]), m.content)
    np.testing.assert_allclose(reference.matrix, MATRIX, rtol=1e-7)
    assert rigid(r, t) and not rigid(2 * r, t) and not rigid(-r, t) and not rigid(r, t * np.nan)


def test_position_body_is_scalar_last_on_the_wire():
    (m,) = MessageReader().feed(position_bytes("P", (1, 2, 3), (0.0, 0.0, 0.6, 0.8)))
    p, q = position_content(m.content)
    np.testing.assert_allclose(p, [1, 2, 3])
    np.testing.assert_allclose(q, [0.8, 0, 0, 0.6], rtol=1e-6)
    (m,) = MessageReader().feed(pack_message("POSITION", "P", struct.pack(">6f", 1, 2, 3, 0, 0.6, 0)))
    np.testing.assert_allclose(position_content(m.content)[1], [0.8, 0, 0.6, 0], rtol=1e-6)  # W >= 0 implied
    (m,) = MessageReader().feed(pack_message("POSITION", "P", struct.pack(">3f", 1, 2, 3)))
    assert position_content(m.content)[1] is None


def test_version_2_content_skips_the_extended_header_and_metadata():
    message = pyigtl.TransformMessage(MATRIX, device_name="Probe", timestamp=5.5)
    message.header_version = 2
    message.metadata = {"TransformStatus": "OK"}
    (m,) = MessageReader().feed(message.pack())
    assert m.version == 2 and m.t_sender_s == pytest.approx(5.5)
    np.testing.assert_array_equal(transform_content(m.content)[1], MATRIX[:3, 3])


def test_timestamp_zero_is_not_set():
    assert math.isnan(sender_seconds(0)) and sender_seconds((7 << 32) | (1 << 31)) == 7.5


def _with_header(message: bytes, **fields) -> bytes:
    names = ("version", "type", "device", "stamp", "body_size", "crc")
    values = dict(zip(names, HEADER.unpack_from(message)))
    values.update(fields)
    return HEADER.pack(*(values[n] for n in names)) + message[HEADER.size:]


GOOD = transform_bytes("Probe", MATRIX, 1.0)
STRING = pack_message("STRING", "Note", b"\x00\x03\x00\x05hello")
GARBAGE = {
    "bad_header": [_with_header(GOOD, version=7), _with_header(GOOD, type=b"TRANS\x01FORM"),
                   _with_header(GOOD, device=b"Pro\xffbe"), b"\x00\x01" + bytes(200)],
    "bad_size": [_with_header(GOOD, body_size=1 << 40), _with_header(GOOD, body_size=52),
                 _with_header(GOOD, body_size=40)[:-8]],
    # a type of no fixed size whose body size lies: only the CRC can tell
    "bad_crc": [_with_header(GOOD, crc=12345), GOOD[:-1] + b"\x55", _with_header(STRING, body_size=30)],
}


@pytest.mark.parametrize("reason, bad", [(r, b) for r, bs in GARBAGE.items() for b in bs])
def test_garbage_is_dropped_counted_and_the_stream_resyncs(reason, bad):
    before, after = _stream(2, "Before"), _stream(3, "After")
    data = b"".join(before) + bad + b"".join(after)
    for chunk in (5, len(data)):
        reader = MessageReader()
        got = [m.device for i in range(0, len(data), chunk) for m in reader.feed(data[i:i + chunk])]
        assert got == ["Before"] * 2 + ["After"] * 3
        assert reader.dropped[reason] == 1 and sum(reader.dropped.values()) == 1
        assert reader.garbage_bytes > 0


def test_random_bytes_never_make_a_message():
    rng = np.random.default_rng(0)
    reader = MessageReader()
    for _ in range(50):
        assert reader.feed(rng.integers(0, 256, 997, dtype=np.uint8).tobytes()) == []
    assert reader.feed(b"".join(_stream(2)))[-1].device == "Probe"  # and resyncs right after
