"""The jitted LUT kernels against the vectorised numpy path and the single-reading path."""
import numba
import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.calib import rotations as rot
from arreg.calib.correction import lut_kernel
from arreg.calib.correction.lut_apply import CellTable

SHAPE = (7, 6, 5)
RES_M = 0.05
ORIGIN_M = np.array([-0.1, 0.2, -0.05])


def _table(rng, spread_rad):
    """Random table; neighbouring error quaternions are ~spread_rad apart."""
    delta = rng.normal(0, 0.01, SHAPE + (3,))
    quat = rot.quat_from_rotvec(rng.normal(0, spread_rad, SHAPE + (3,)))
    quat *= rng.choice([-1.0, 1.0], SHAPE)[..., None]  # either hemisphere: the kernel must take the short arc
    return CellTable(ORIGIN_M, RES_M, delta, quat)


def _positions(rng, n):
    """Inside the grid and up to half a box beyond it on every side."""
    span = RES_M * (np.array(SHAPE) - 1)
    return rng.uniform(ORIGIN_M - 0.5 * span, ORIGIN_M + 1.5 * span, (n, 3))


@pytest.mark.parametrize("spread_rad", [0.005, 0.05, 0.6])  # series branch only, both, mostly trig
def test_kernel_matches_numpy_path(rng, spread_rad):
    table = _table(rng, spread_rad)
    p = _positions(rng, 5000)
    d_k, q_k = table.interpolate(p)
    d_n, q_n = table.interpolate_numpy(p)
    # same formulas in the same order: far inside the 1e-9 m / 1e-7 degree budget
    assert_allclose(d_k, d_n, rtol=0, atol=1e-12)
    assert_allclose(rot.angle_between_deg(q_k, q_n), 0, atol=1e-10)
    assert_allclose(np.linalg.norm(q_k, axis=1), 1, atol=1e-9)


def test_kernel_matches_single_reading_path(rng):
    table = _table(rng, 0.05)
    p = _positions(rng, 300)
    d_k, q_k = table.interpolate(p)
    one = np.array([table.interpolate_one(*x) for x in p.tolist()])  # trig slerp, no series
    assert_allclose(d_k, one[:, :3], rtol=0, atol=1e-9)
    assert_allclose(rot.angle_between_deg(q_k, one[:, 3:]), 0, atol=1e-7)


def test_outside_the_grid_is_clamped_to_its_box(rng):
    table = _table(rng, 0.05)
    p = _positions(rng, 2000)
    lo, hi = ORIGIN_M, ORIGIN_M + RES_M * (np.array(SHAPE) - 1)
    outside = np.any((p < lo) | (p > hi), axis=1)
    assert outside.sum() > 500
    d_out, q_out = table.interpolate(p[outside])
    d_box, q_box = table.interpolate(np.clip(p[outside], lo, hi))
    assert_allclose(d_out, d_box, rtol=0, atol=0)
    assert_allclose(q_out, q_box, rtol=0, atol=0)
    # a grid point reproduces its own table entry
    d_pt, _ = table.interpolate(ORIGIN_M + RES_M * np.array([[3, 2, 4]]))
    assert_allclose(d_pt[0], table.values[3 * 30 + 2 * 5 + 4, :3], atol=1e-15)


@pytest.mark.parametrize("local", [True, False])
def test_fused_correct_matches_composing_the_interpolated_error(rng, local):
    table = _table(rng, 0.05)
    p = _positions(rng, 3000)
    q = rot.normalize(rng.normal(size=(3000, 4)))
    cp, cq = table.correct(p[:, ::-1][:, ::-1], q, local)  # a non-contiguous view is accepted
    d_n, e_n = table.interpolate_numpy(p)
    expect_q = rot.quat_multiply(q, e_n) if local else rot.quat_multiply(e_n, q)
    assert_allclose(cp, p + d_n, rtol=0, atol=1e-9)
    assert_allclose(rot.angle_between_deg(cq, expect_q), 0, atol=1e-7)


def test_empty_batch(rng):
    table = _table(rng, 0.05)
    cp, cq = table.correct(np.empty((0, 3)), np.empty((0, 4)), True)
    assert cp.shape == (0, 3) and cq.shape == (0, 4)


def test_nan_position_gives_nan_not_a_stray_read(rng):
    table = _table(rng, 0.05)
    p = np.array([[np.nan, 0.3, 0.0], [0.0, 0.3, np.nan], [np.inf, -np.inf, 0.0]])
    d, q = table.interpolate(p)
    assert np.isnan(d[:2]).all() and np.isnan(q[:2]).all()
    d_box, q_box = table.interpolate(np.clip(p[2:], ORIGIN_M, ORIGIN_M + RES_M * (np.array(SHAPE) - 1)))
    assert_allclose(d[2:], d_box, atol=0)  # infinities clamp like any far reading
    assert_allclose(q[2:], q_box, atol=0)


def test_mismatched_lengths_are_refused(rng):
    with pytest.raises(ValueError, match="3 positions but 2 quaternions"):
        _table(rng, 0.05).correct(np.zeros((3, 3)), np.tile([1.0, 0, 0, 0], (2, 1)), True)


@pytest.mark.parametrize("n", [1, lut_kernel.BLOCK - 1, lut_kernel.BLOCK, lut_kernel.BLOCK + 1])
def test_partial_and_single_blocks(rng, n):
    table = _table(rng, 0.05)
    p = _positions(rng, n)
    d_k, q_k = table.interpolate(p)
    d_n, q_n = table.interpolate_numpy(p)
    assert_allclose(d_k, d_n, rtol=0, atol=1e-12)
    assert_allclose(rot.angle_between_deg(q_k, q_n), 0, atol=1e-10)


def _kernel_args(table, rng, n):
    p = _positions(rng, n)
    p[::997] = np.nan  # NaN readings scattered through the blocks
    return table._kernel_args, p, rot.normalize(rng.normal(size=(n, 4)))


@pytest.mark.slow
@pytest.mark.parametrize("local", [True, False])
def test_threaded_is_bit_identical_to_serial(rng, local):
    # spread 0.05 rad: most blocks hold readings of both the series and the trig path
    table_args, p, q = _kernel_args(_table(rng, 0.05), rng, lut_kernel.PARALLEL_MIN + 1000)
    serial = np.empty_like(p), np.empty_like(q)
    threaded = np.empty_like(p), np.empty_like(q)
    lut_kernel._correct_serial(*table_args, p, q, local, *serial)
    lut_kernel._correct_parallel(*table_args, p, q, local, *threaded)
    assert np.array_equal(serial[0], threaded[0], equal_nan=True)
    assert np.array_equal(serial[1], threaded[1], equal_nan=True)
    out_s, out_t = np.empty((len(p), 7)), np.empty((len(p), 7))
    lut_kernel._interpolate_serial(*table_args, p, out_s)
    lut_kernel._interpolate_parallel(*table_args, p, out_t)
    assert np.array_equal(out_s, out_t, equal_nan=True)
    assert np.isnan(out_s[::997]).all() and not np.isnan(np.delete(out_s, np.s_[::997], axis=0)).any()


def test_thread_count_is_numbas(rng):
    n = lut_kernel.PARALLEL_MIN
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        assert not lut_kernel._threaded(n)
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
        assert lut_kernel._threaded(n) == (numba.config.NUMBA_NUM_THREADS > 1)
        assert not lut_kernel._threaded(n - 1)  # small batches stay on the calling thread
    finally:
        numba.set_num_threads(before)
