import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.app.pipeline.latency import estimate_latency
from arreg.app.pipeline.tracker_stream import DROPOUT, OK, OUT_OF_SPAN, TrackerStream
from arreg.calib import rotations as rot
from arreg.tracking.fob.trajectory import head_motion


def _stream(rate=100.0, shift=0.0, duration=8.0):
    traj = head_motion()
    t = np.arange(0.0, duration, 1 / rate)
    p, q = traj.at(t)
    return traj, TrackerStream(t + shift, p, q)


def test_interpolation_is_exact_for_linear_motion_and_constant_rate_rotation():
    t = np.array([0.0, 0.01, 0.02])
    pos = np.array([[0, 0, 0], [1, 2, 3], [2, 4, 6]], float)
    quat = rot.quat_from_rotvec(np.array([[0, 0, 0], [0, 0, 0.1], [0, 0, 0.2]]))
    p, q, status = TrackerStream(t, pos, quat).poses_at([0.0025, 0.015])
    assert list(status) == [OK, OK]
    assert_allclose(p, [[0.25, 0.5, 0.75], [1.5, 3, 4.5]])
    assert_allclose(rot.rotvec_from_quat(q), [[0, 0, 0.025], [0, 0, 0.15]], atol=1e-12)


def test_latency_reads_later_records():
    traj, s = _stream(shift=0.03)  # records stamped 30 ms late: the reader asks 30 ms later
    p, q, status = s.poses_at(np.array([2.0, 3.5]) + 0.03)
    tp, tq = traj.at(np.array([2.0, 3.5]))
    assert np.all(status == OK)
    assert_allclose(p, tp, atol=2e-5)  # linear interpolation of a smooth 100 Hz trajectory
    assert np.all(rot.angle_between_deg(q, tq) < 0.01)


def test_gaps_and_span_are_marked_never_extrapolated():
    t = np.array([0.0, 0.01, 0.02, 0.5, 0.51])
    s = TrackerStream(t, np.zeros((5, 3)), np.tile(rot.IDENTITY_WXYZ, (5, 1)), max_gap_s=0.1)
    p, q, status = s.poses_at([0.005, 0.2, -0.1, 0.6])
    assert list(status) == [OK, DROPOUT, OUT_OF_SPAN, OUT_OF_SPAN]
    assert np.all(np.isnan(p[1:])) and np.all(np.isnan(q[1:]))


def test_bad_streams_are_refused():
    with pytest.raises(ValueError, match="at least two"):
        TrackerStream(np.array([0.0]), np.zeros((1, 3)), np.array([rot.IDENTITY_WXYZ]))
    with pytest.raises(ValueError, match="backwards"):
        TrackerStream(np.array([0.0, -1.0]), np.zeros((2, 3)), np.tile(rot.IDENTITY_WXYZ, (2, 1)))


@pytest.mark.parametrize("true_latency", [0.0, 0.045, -0.02])
def test_latency_estimate_recovers_a_known_lag(true_latency):
    rng = np.random.default_rng(3)
    traj, s = _stream(shift=true_latency)
    frame_t = 1.0 + np.arange(150) / 30.0
    _, vq = traj.at(frame_t)
    vq = rot.quat_multiply(rot.quat_from_rotvec(rng.normal(0, np.radians(0.05), (150, 3))), vq)
    vq[40:45] = np.nan  # frames without a landmark pose
    est = estimate_latency(s, frame_t, vq)
    assert est["correlation"] > 0.9
    assert abs(est["latency_s"] - true_latency) < 0.004


def test_latency_estimate_says_so_when_it_cannot():
    _, s = _stream()
    est = estimate_latency(s, np.arange(10) / 30.0 + 1, np.full((10, 4), np.nan))
    assert np.isnan(est["latency_s"]) and est["pairs"] == 0


def test_duplicate_stamps_are_counted_and_gaps_summarised():
    t = np.array([0.0, 0.01, 0.01, 0.01, 0.02, 0.3, 0.31])
    s = TrackerStream(t, np.arange(21.0).reshape(7, 3), np.tile(rot.IDENTITY_WXYZ, (7, 1)), max_gap_s=0.1)
    assert_allclose(s.t_s, [0.0, 0.01, 0.02, 0.3, 0.31])
    assert_allclose(s.position_m[1], [9, 10, 11])  # the last record of the stamp is kept
    f = s.faults()
    assert f == {"records": 5, "duplicate_timestamps": 2, "gaps": 1, "longest_gap_s": pytest.approx(0.28)}


def test_one_reading_is_the_batch_reading_bit_for_bit():
    t = np.array([0.0, 0.01, 0.02, 0.5, 0.51, 0.52])
    _, q = head_motion().at(t)
    s = TrackerStream(t, np.random.default_rng(1).normal(size=(6, 3)), q, max_gap_s=0.1)
    times = [0.0, 0.0031, 0.01, 0.0199, 0.2, 0.505, 0.52, -0.1, 0.6]
    p, q, status = s.poses_at(times)
    for k, time_s in enumerate(times):
        r = s.reading_at(time_s)
        assert r.status == status[k]
        np.testing.assert_array_equal(r.position_m, p[k])
        np.testing.assert_array_equal(r.quat_wxyz, q[k])
