"""The clock offset between two pose streams, from their motion, whatever the fixed transforms."""
import numpy as np
import pytest

from arreg.calib import rotations as rot
from arreg.calib.clock_offset import estimate_clock_offset
from arreg.calib.transforms import invert_transform, pq_from_transform, transform_from_pq


def _body(t, rng_seed=0):
    """Stations: holds and smooth moves with turns (a freehand operator)."""
    g = np.random.default_rng(rng_seed)
    stations_p = g.uniform(-0.3, 0.3, (200, 3))
    stations_r = g.normal(0, 0.6, (200, 3))
    k = np.floor(t).astype(int)
    s = np.clip((t - k - 0.5) / 0.5, 0, 1)
    s = s ** 3 * (10 - 15 * s + 6 * s * s)
    p = stations_p[k] + s[:, None] * (stations_p[k + 1] - stations_p[k])
    q = rot.quat_slerp(rot.quat_from_rotvec(stations_r[k]), rot.quat_from_rotvec(stations_r[k + 1]), s)
    return p, q


def _stream(t_true, offset, a2body, world2b, rng, pos_sigma, ang_sigma):
    """Readings of a frame rigidly on the body, in another world frame, stamped ``offset`` late."""
    p, q = _body(t_true)
    m = world2b @ transform_from_pq(p, q) @ a2body
    pos, quat = pq_from_transform(m)
    pos = pos + pos_sigma * rng.standard_normal(pos.shape)
    quat = rot.quat_multiply(quat, rot.quat_from_rotvec(ang_sigma * rng.standard_normal((len(t_true), 3))))
    return t_true + offset, pos, quat


@pytest.mark.parametrize("offset", [0.030, -0.0125])
def test_offset_recovered_within_2_ms_whatever_the_fixed_transforms(offset):
    rng = np.random.default_rng(1)
    t_a = np.cumsum(rng.uniform(0.8, 1.2, 3000) / 80.0)  # 80 Hz with jitter, ~37 s
    t_b = np.cumsum(rng.uniform(0.8, 1.2, 2200) / 60.0)
    t_b = t_b[t_b < t_a[-1]]
    lever = transform_from_pq([0.04, -0.06, 0.05], rot.quat_from_rotvec([0.3, -0.2, 1.5]))
    elsewhere = invert_transform(transform_from_pq([1.9, 0.4, 0.5], rot.quat_from_rotvec([2.0, 0.5, -1.0])))
    a = _stream(t_a, 0.0, np.eye(4), np.eye(4), rng, 0.0007, np.radians(0.1))
    b = _stream(t_b, offset, lever, elsewhere, rng, 0.00025, np.radians(0.1))
    found = estimate_clock_offset(*a, *b)
    assert found.ok and abs(found.offset_s - offset) < 0.002
    assert found.correlation > 0.8 and found.overlap_s > 30
    unix = 1.7e9  # sender stamps are seconds since 1970: the time base must not lose the step there
    assert abs(estimate_clock_offset(a[0] + unix, *a[1:], b[0] + unix, *b[1:]).offset_s - offset) < 0.002
    swapped = estimate_clock_offset(*b, *a)  # the convention: B stamps offset_s later than A
    assert abs(swapped.offset_s + offset) < 0.002


def test_no_motion_or_no_overlap_gives_nan():
    t = np.arange(0, 10, 0.0125)
    still = (t, np.zeros((len(t), 3)), np.tile(rot.IDENTITY_WXYZ, (len(t), 1)))
    assert not estimate_clock_offset(*still, *still).ok
    p, q = _body(t)
    short = (t[:100], p[:100], q[:100])
    result = estimate_clock_offset(*short, *short)
    assert not result.ok and result.to_json()["offset_s"] is None
