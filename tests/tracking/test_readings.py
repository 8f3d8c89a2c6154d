"""TrackerReadings: one batch type, sliced and joined as batches, never iterated record by record."""
import numpy as np
import pytest
from numpy.testing import assert_array_equal

from arreg.calib import rotations as rot
from arreg.tracking.readings import TrackerReadings


def _batch(n, bird=2, t0=0.0):
    return TrackerReadings(t0 + np.arange(n, dtype=float), np.full(n, bird), np.arange(3 * n, dtype=float).reshape(n, 3),
                           np.tile(rot.IDENTITY_WXYZ, (n, 1)))


def test_shapes_are_checked():
    with pytest.raises(ValueError, match=r"position_m has shape \(2, 2\), expected \(2, 3\)"):
        TrackerReadings(np.zeros(2), np.zeros(2, int), np.zeros((2, 2)), None)


def test_an_integer_index_gives_a_batch_of_one_and_out_of_range_raises():
    b = _batch(3)
    one = b[-1]
    assert isinstance(one, TrackerReadings) and len(one) == 1 and one.t_host_s.tolist() == [2.0]
    with pytest.raises(IndexError):
        b[3]
    with pytest.raises(TypeError):
        list(b)  # a batch is not a sequence of per-record objects


def test_concat_joins_in_order_and_refuses_mixed_formats_or_frames():
    a, c = _batch(2), _batch(3, bird=3, t0=10.0)
    both = TrackerReadings.concat(iter([a, c]))
    assert_array_equal(both.t_host_s, [0, 1, 10, 11, 12]) and both.birds() == [2, 3]
    assert_array_equal(both.of_bird(3).position_m, c.position_m)
    with pytest.raises(ValueError, match="with and without quat_wxyz"):
        TrackerReadings.concat([a, TrackerReadings(a.t_host_s, a.bird, a.position_m, None)])
    with pytest.raises(ValueError, match="different frames"):
        TrackerReadings.concat([a, TrackerReadings(a.t_host_s, a.bird, a.position_m, a.quat_wxyz, src="tip", dst="base")])
    assert len(TrackerReadings.concat([])) == 0


def test_a_reading_as_a_named_pose():
    b = TrackerReadings(np.zeros(1), np.zeros(1, int), np.array([[0.1, 0.2, 0.3]]), np.array([rot.IDENTITY_WXYZ]),
                        src="tip", dst="base")
    assert b.pose(0).name == "tip2base" and b.pose(0).position_m.tolist() == [0.1, 0.2, 0.3]


def test_the_senders_stamps_travel_with_slices_and_joins():
    a = TrackerReadings(np.arange(3.0), np.zeros(3, int), np.zeros((3, 3)), np.tile(rot.IDENTITY_WXYZ, (3, 1)),
                        t_sender_s=1.7e9 + np.arange(3.0))
    assert_array_equal(a[1:].t_sender_s, 1.7e9 + np.array([1.0, 2.0]))
    assert_array_equal(TrackerReadings.concat([a, a]).t_sender_s[3:], a.t_sender_s)
    assert _batch(2).t_sender_s is None  # the FOB sends no stamp of its own
    with pytest.raises(ValueError, match="with and without t_sender_s"):
        TrackerReadings.concat([a, _batch(2)])
    with pytest.raises(ValueError, match=r"t_sender_s has shape \(2,\), expected \(3,\)"):
        TrackerReadings(a.t_host_s, a.bird, a.position_m, a.quat_wxyz, t_sender_s=np.zeros(2))
