import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from arreg.calib import rotations as rot
from arreg.tracking.fob import scaling
from arreg.tracking.fob.records import (SCALAR_FORMATS, Format, Layout, decode_pose, decode_pose_one, decode_words,
                                        decode_words_one, encode_pose, encode_record, encode_words)

ERT_STEP_M = scaling.step(144.0) * scaling.INCH_M


def test_manual_example_words_to_bytes():
    assert encode_words([0x1122, 0x3344, 0x5566]) == bytes.fromhex("C8 08 51 19 59 2A")


def test_manual_example_bytes_to_words_drop_the_two_unsent_bits():
    words = decode_words(np.frombuffer(bytes.fromhex("C8085119592A"), np.uint8))
    assert [w & 0xFFFF for w in words] == [0x1122 & ~3, 0x3344, 0x5566 & ~3]


def test_negative_words_and_phasing_only_on_first_byte():
    data = encode_words([-4, -32768, 32764])
    assert data[0] & 0x80 and not any(b & 0x80 for b in data[1:])
    assert list(decode_words(np.frombuffer(data, np.uint8))) == [-4, -32768, 32764]


@pytest.mark.parametrize("fmt", list(Format))
def test_every_format_round_trips_a_pose(fmt, rng):
    p = rng.uniform(-1.5, 1.5, 3)
    q = rot.canonical(rot.normalize(rng.normal(size=4)))
    words = encode_pose(p, q, fmt, 144.0)
    assert len(words) == fmt.n_words
    pos, quat = decode_pose(decode_words(np.frombuffer(encode_words(words), np.uint8)), fmt, 144.0)
    if fmt.has_position:
        assert_allclose(pos, p, atol=ERT_STEP_M / 2 + 1e-12)
    else:
        assert pos is None
    if fmt.has_orientation:
        assert rot.angle_between_deg(quat, q) < 0.05
    else:
        assert quat is None


def test_matrix_words_are_the_manuals_direction_cosines_column_by_column():
    az, el, ro = np.radians([30.0, 20.0, 10.0])
    q = rot.quat_from_euler_zyx(az, el, ro)
    m = scaling.from_word(encode_pose(None, q, Format.MATRIX, 144.0), 1.0)
    # manual: M(1,1)=cosE cosA, M(1,2)=cosE sinA, M(1,3)=-sinE; column 1 is sent first
    assert_allclose(m[[0, 3, 6]], [np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), -np.sin(el)], atol=1e-4)


def test_angles_words_are_azimuth_elevation_roll_degrees():
    q = rot.quat_from_euler_zyx(*np.radians([30.0, -20.0, 10.0]))
    assert_allclose(scaling.from_word(encode_pose(None, q, Format.ANGLES, 144.0), 180.0), [30, -20, 10], atol=0.011)


def test_quaternion_convention_device_sends_transmitter2receiver():
    q_r2t = rot.quat_from_euler_zyx(0.5, 0.2, -0.1)
    words = encode_pose(np.zeros(3), q_r2t, Format.POSITION_QUATERNION, 36.0)
    _, as_is = decode_pose(words, Format.POSITION_QUATERNION, 36.0, quaternion="as-is")
    _, default = decode_pose(words, Format.POSITION_QUATERNION, 36.0)
    assert rot.angle_between_deg(default, q_r2t) < 0.02
    assert rot.angle_between_deg(as_is, rot.quat_conjugate(q_r2t)) < 0.02
    with pytest.raises(ValueError, match="quaternion convention"):
        decode_pose(words, Format.POSITION_QUATERNION, 36.0, quaternion="flipped")


def test_full_scales_and_saturation():
    words = encode_pose([0.5, 0, 0], rot.IDENTITY_WXYZ, Format.POSITION, 36.0)
    assert_allclose(decode_pose(words, Format.POSITION, 36.0)[0], [0.5, 0, 0], atol=scaling.step(36) * 0.0254)
    # 2 m is beyond the 36 in (0.91 m) scale: it saturates, not wraps
    words = encode_pose([2.0, -2.0, 0], rot.IDENTITY_WXYZ, Format.POSITION, 36.0)
    assert list(words[:2]) == [32764, -32768]


def test_layout_lengths_and_group_address_byte():
    layout = Layout(Format.POSITION_QUATERNION, group=True, button=True)
    assert layout.n_bytes == 16 and Layout(Format.POSITION_QUATERNION, group=True).n_bytes == 15
    rec = encode_record(np.zeros(7, int), layout, address=3, button=1)
    assert rec[-1] == 3 and rec[-2] == 1 and len(rec) == 16
    with pytest.raises(ValueError, match="address byte"):
        encode_record(np.zeros(7, int), layout)
    with pytest.raises(ValueError, match="needs 7 words"):
        encode_record(np.zeros(6, int), layout, address=1)


unit_quats = st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(lambda v: np.linalg.norm(v) > 0.1)
positions = st.lists(st.floats(-3.6, 3.6), min_size=3, max_size=3)  # inside 144 in = 3.66 m


@settings(max_examples=150, deadline=None)
@given(positions, unit_quats, st.sampled_from([Format.POSITION_QUATERNION, Format.POSITION_MATRIX,
                                               Format.POSITION_ANGLES]))
def test_any_pose_in_range_round_trips_within_one_step(p, q, fmt):
    q = rot.canonical(rot.normalize(np.array(q)))
    data = encode_words(encode_pose(p, q, fmt, 144.0))
    pos, quat = decode_pose(decode_words(np.frombuffer(data, np.uint8)), fmt, 144.0)
    assert np.all(np.abs(pos - p) <= ERT_STEP_M / 2 + 1e-12)
    # one step of 1/8192 per component (or 180/8192 deg per angle) is well under 0.05 deg,
    # except ANGLES near gimbal lock where roll and azimuth trade off
    if fmt is not Format.POSITION_ANGLES or abs(rot.euler_zyx_from_quat(q)[1]) < np.radians(85):
        assert rot.angle_between_deg(quat, q) < 0.05
    if fmt is Format.POSITION_QUATERNION:  # component-wise: within one step before renormalising
        raw = scaling.from_word(decode_words(np.frombuffer(data, np.uint8))[3:], 1.0)
        assert np.all(np.abs(raw - rot.canonical(rot.quat_conjugate(q))) <= scaling.step(1.0) + 1e-12)


@pytest.mark.parametrize("fmt", sorted(SCALAR_FORMATS))
@pytest.mark.parametrize("quaternion", ["conjugate", "as-is"])
def test_one_record_in_plain_python_gives_the_numpy_paths_bits(fmt, quaternion):
    """``decode_words_one``/``decode_pose_one`` (the serving path) against the batched numpy
    decode: the same words and the same float bits, signs of zero included."""
    rng = np.random.default_rng(7)
    fmt = Format(fmt)
    for i in range(1500):
        words = encode_pose(rng.uniform(-3, 3, 3), rot.normalize(rng.normal(size=4)), fmt, 144.0)
        if i % 3 == 0:  # arbitrary words too, not only what an encoder makes
            words = rng.integers(-8192, 8192, size=len(words)) * 4
        record = encode_words(words)
        assert decode_words_one(record, fmt.n_words) == decode_words(np.frombuffer(record, np.uint8)).tolist()
        try:
            p, q = decode_pose(np.asarray(words)[None], fmt, 144.0, quaternion)
        except ValueError:  # a zero quaternion: the scalar path refuses it too
            with pytest.raises(ValueError):
                decode_pose_one(words.tolist(), fmt, 144.0, quaternion)
            continue
        p1, q1 = decode_pose_one(words.tolist(), fmt, 144.0, quaternion)
        for batched, one in ((p, p1), (q, q1)):
            if batched is None:
                assert one is None
            else:
                assert batched[0].tolist() == one and np.array_equal(np.signbit(batched[0]), np.signbit(one))

