"""Pairing EM readings with the truth interpolated to their instants; skew rejections counted."""
import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.calib import rotations as rot
from arreg.calib.time_pairing import interpolate_poses, pair_by_time


def _truth(t):
    """A body moving at 1 m/s along x and turning at 1 rad/s about z."""
    return np.column_stack([t, 0 * t, 0 * t]), rot.quat_from_rotvec(np.column_stack([0 * t, 0 * t, t]))


def test_interpolation_is_linear_in_position_and_slerp_in_rotation():
    t = np.array([0.0, 0.1, 0.2])
    p, q = _truth(t)
    pi, qi = interpolate_poses(t, p, q, [0.05, 0.15, -1.0, 5.0])
    assert_allclose(pi[:2, 0], [0.05, 0.15])
    assert_allclose(rot.angle_between_rad(qi[:2], _truth(np.array([0.05, 0.15]))[1]), 0, atol=1e-12)
    assert_allclose(pi[2:, 0], [0.0, 0.2])  # clamped, never extrapolated


def test_pairs_are_the_truth_at_each_em_instant():
    rng = np.random.default_rng(0)
    t_truth = np.cumsum(rng.uniform(0.012, 0.02, 200))
    p, q = _truth(t_truth)
    t_em = np.sort(rng.uniform(t_truth[0], t_truth[-1], 300))
    pairs = pair_by_time(t_em, t_truth, p, q, max_skew_s=0.02)
    assert len(pairs) == 300 and pairs.rejected_skew == 0 and pairs.rejected_outside == 0
    want_p, want_q = _truth(t_em)
    assert_allclose(pairs.position_m, want_p, atol=1e-12)
    assert rot.angle_between_rad(pairs.quat_wxyz, want_q).max() < 1e-9


def test_readings_far_from_any_truth_reading_are_rejected_and_counted():
    t_truth = np.array([0.0, 0.01, 0.02, 0.10, 0.11])  # a 80 ms gap
    p, q = _truth(t_truth)
    t_em = np.array([-0.01, 0.005, 0.022, 0.05, 0.06, 0.098, 0.105, 0.2])
    pairs = pair_by_time(t_em, t_truth, p, q)  # 5 ms default
    assert pairs.index.tolist() == [1, 2, 5, 6]
    assert pairs.rejected_skew == 2 and pairs.rejected_outside == 2
    assert pairs.skew_s.max() <= 0.005
    assert_allclose(pairs.position_m[:, 0], t_em[pairs.index])


def test_bad_input():
    p, q = _truth(np.array([0.0, 1.0]))
    with pytest.raises(ValueError, match="increasing"):
        pair_by_time([0.5], [1.0, 0.0], p, q)
    with pytest.raises(ValueError, match="max_skew_s"):
        pair_by_time([0.5], [0.0, 1.0], p, q, max_skew_s=-1)
    empty = pair_by_time([0.5, 0.6], [], np.zeros((0, 3)), np.zeros((0, 4)))
    assert len(empty) == 0 and empty.rejected_outside == 2
