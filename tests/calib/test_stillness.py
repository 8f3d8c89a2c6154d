"""Still windows of a hand-held body: holds found, moves and slow drifts refused."""
import numpy as np
from numpy.testing import assert_allclose

from arreg.calib import rotations as rot
from arreg.calib.stillness import Thresholds, still_mask, still_windows


def _holds(t, rng):
    """Still 0..1 s (with tremor and noise), moving 1..1.5 s, still 1.5..2.2 s, drifting slowly after."""
    p = np.zeros((len(t), 3))
    s = np.clip((t - 1.0) / 0.5, 0, 1)
    p[:, 0] = 0.3 * s ** 3 * (10 - 15 * s + 6 * s * s) + 0.05 * np.clip(t - 2.2, 0, None)  # 50 mm/s drift
    p += 0.0001 * np.sin(2 * np.pi * 9 * t)[:, None] + 0.00025 * rng.standard_normal(p.shape)
    q = rot.quat_from_rotvec(np.column_stack([0 * t, 0 * t, 0.8 * s]))
    return p, q


def test_holds_are_found_and_moves_are_not():
    rng = np.random.default_rng(0)
    t = np.cumsum(rng.uniform(0.8, 1.2, 300) / 100.0)
    p, q = _holds(t, rng)
    mask = still_mask(t, p, q, t)
    windows = still_windows(t, mask, 0.5)
    assert len(windows) == 2
    (a0, a1), (b0, b1) = windows
    assert_allclose([t[a0], t[a1]], [0.05, 0.95], atol=0.06)  # half a baseline in from each end
    assert_allclose([t[b0], t[b1]], [1.55, 2.2], atol=0.08)
    assert not mask[(t > 1.1) & (t < 1.4)].any() and not mask[t > 2.35].any()


def test_turning_in_place_is_not_still_and_thresholds_are_the_callers():
    t = np.arange(0, 2, 0.01)
    q = rot.quat_from_rotvec(np.column_stack([0.2 * t, 0 * t, 0 * t]))  # 0.2 rad/s, no translation
    p = np.zeros((len(t), 3))
    assert not still_mask(t, p, q, t).any()
    assert still_mask(t, p, q, t, Thresholds(max_angular_speed_rad_s=0.3))[10:-10].all()
    assert still_windows(t, np.ones(len(t), bool), 2.5) == []
    assert still_mask(t[:1], p[:1], q[:1], t).sum() == 0
