"""Jitted kernels of the LUT batch path (paper §4.3), the fast path of ``LutModel.correct``.

Per reading they do what :meth:`CellTable.interpolate_numpy` does in vectorised numpy,
in float64: the same cell lookup with clamping to the grid's box, trilinear position,
and the paper's 4 + 2 + 1 slerps (x, then y, then z) of the 8 corner orientation errors
along the shorter arc.

Readings go through in blocks of :data:`BLOCK`:
first every reading's cell is located, then the 8 corner rows of all of them are
gathered into a small struct-of-arrays buffer, then the slerp chain runs over the block.
Separating the gather lets the CPU keep many table reads in flight instead of waiting for
each reading's corners before its arithmetic; 64 readings keep the buffers in L1. The
chain uses the small-angle series for the slerp weights (every neighbouring pair of a
real 5 cm table is far below 0.1 rad); a reading with any wider pair is recomputed with
the trig formula (:func:`_interpolate`), so each result is exactly the per-reading one.

Batches of at least :data:`PARALLEL_MIN` readings are split across threads
(``numba.prange`` over chunks of :data:`CHUNK_BLOCKS` blocks). The thread count is numba's:
``numba.set_num_threads(n)``, or the ``NUMBA_NUM_THREADS`` environment variable read when
numba is imported (set it to 1 for worker processes that already fill the cores). A
reading's result does not depend on the block or thread it ran in, so the threaded result
is bit-identical to the serial one.

Compiled with ``cache=True`` (machine code kept in ``__pycache__``), so only the first
run on a machine pays the compile time; ``error_model="numpy"`` drops Python's
division-by-zero checks from the inner loops (the divisor here is never 0). ``fastmath``
stays off (FMA contraction gained too little to leave IEEE order) and a grid point's row
stays 7 doubles (padding it to 64 bytes was slower). Every step kept or rejected is timed by
``benchmarks/bench_lut.py``; the figures are in ``benchmarks/RESULTS.md``.
"""
from __future__ import annotations

import math

import numba
import numpy as np

TINY = 1e-30  # keeps sin(t·θ)/sin(θ) finite (= t) when two corners are equal
# Below this angle between two blended quaternions the slerp weights come from a series
# (relative error < 1e-11); wider pairs use the trig formula.
SERIES_MAX_RAD = 0.1
SERIES_MAX_U = 1.0 - math.cos(SERIES_MAX_RAD)
BLOCK = 64  # readings per block: corner buffer 8·7·64 doubles = 28 KiB, inside L1
CHUNK_BLOCKS = 64  # blocks a thread takes at a time (4096 readings; its buffers are allocated once)
PARALLEL_MIN = 1 << 15  # fewer readings run on the calling thread (thread start-up would dominate)

_JIT = dict(cache=True, fastmath=False, nogil=True, error_model="numpy")


@numba.njit(inline="always", **_JIT)
def _series(t):
    """``(t, t(1-t²)/6, t(7-10t²+3t⁴)/360)``: sin(tθ)/sin θ = t + x·[1] + x²·[2] for x = θ²."""
    t2 = t * t
    return t, t * (1.0 - t2) * (1.0 / 6.0), t * (7.0 + t2 * (3.0 * t2 - 10.0)) * (1.0 / 360.0)


@numba.njit(inline="always", **_JIT)
def _blend_series(a, b, wt, ws):
    """Lerp entries 0-2 and shorter-arc slerp entries 3-6 of 7-tuples a, b; series weights.

    ``wt``, ``ws``: :func:`_series` of t and of 1 - t. θ² comes from u = 1 - |cos θ| by
    the acos² series to u⁴ (< 1e-10 relative at 0.1 rad). Returns the blend and u: the
    result is only valid for u <= SERIES_MAX_U (no branch, so a block's chain vectorises).
    """
    t = wt[0]
    d = a[3] * b[3] + a[4] * b[4] + a[5] * b[5] + a[6] * b[6]
    u = 1.0 - abs(d)
    x = u * (2.0 + u * (1.0 / 3.0 + u * (8.0 / 45.0 + u * (4.0 / 35.0))))
    w0 = ws[0] + x * (ws[1] + x * ws[2])
    w1 = math.copysign(t + x * (wt[1] + x * wt[2]), d)
    return (a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), a[2] + t * (b[2] - a[2]),
            w0 * a[3] + w1 * b[3], w0 * a[4] + w1 * b[4], w0 * a[5] + w1 * b[5], w0 * a[6] + w1 * b[6]), u


@numba.njit(inline="always", **_JIT)
def _blend(a, b, wt, ws):
    """:func:`_blend_series`, with the trig weights for a pair wider than SERIES_MAX_RAD."""
    out, u = _blend_series(a, b, wt, ws)
    if not u > SERIES_MAX_U:  # NaN stays on the series side and gives NaN
        return out, u
    d = a[3] * b[3] + a[4] * b[4] + a[5] * b[5] + a[6] * b[6]
    theta = math.acos(min(abs(d), 1.0)) + TINY
    inv = 1.0 / math.sin(theta)
    w0 = math.sin(ws[0] * theta) * inv
    w1 = math.copysign(math.sin(wt[0] * theta) * inv, d)
    return (out[0], out[1], out[2],
            w0 * a[3] + w1 * b[3], w0 * a[4] + w1 * b[4], w0 * a[5] + w1 * b[5], w0 * a[6] + w1 * b[6]), u


@numba.njit(inline="always", **_JIT)
def _row(values, i):
    return values[i, 0], values[i, 1], values[i, 2], values[i, 3], values[i, 4], values[i, 5], values[i, 6]


@numba.njit(inline="always", **_JIT)
def _lane(c, k, i):
    """Corner k of block lane i from the (8, 7, BLOCK) buffer."""
    return c[k, 0, i], c[k, 1, i], c[k, 2, i], c[k, 3, i], c[k, 4, i], c[k, 5, i], c[k, 6, i]


@numba.njit(inline="always", **_JIT)
def _cell_fraction(v, origin, inv_res, n):
    """Cell index along one axis and the fraction in it; outside the grid, clamped to its box.

    A NaN coordinate gives cell 0 and a NaN fraction, so the result is NaN, never a read
    outside the table (numba does not check bounds).
    """
    f = (v - origin) * inv_res
    if f < 0.0:
        f = 0.0
    elif f > n - 1.0:
        f = n - 1.0
    i = min(int(f), n - 2) if f == f else 0  # f >= 0, so truncation is floor
    return i, f - i


@numba.njit(inline="always", **_JIT)
def _chain(x0, x1, x2, x3, x4, x5, x6, x7, tx, ty, tz, series_only):
    """The paper's 4 + 2 + 1 blends of corners (bx, by, bz) = x[4bx + 2by + bz], and max u.

    ``series_only``: :func:`_blend_series` (valid if max u <= SERIES_MAX_U), else :func:`_blend`.
    """
    blend = _blend_series if series_only else _blend
    wx, vx = _series(tx), _series(1.0 - tx)
    wy, vy = _series(ty), _series(1.0 - ty)
    wz, vz = _series(tz), _series(1.0 - tz)
    c00, u0 = blend(x0, x4, wx, vx)
    c01, u1 = blend(x1, x5, wx, vx)
    c10, u2 = blend(x2, x6, wx, vx)
    c11, u3 = blend(x3, x7, wx, vx)
    c0, u4 = blend(c00, c10, wy, vy)
    c1, u5 = blend(c01, c11, wy, vy)
    e, u6 = blend(c0, c1, wz, vz)
    return e, max(max(max(u0, u1), max(u2, u3)), max(max(u4, u5), u6))


@numba.njit(inline="always", **_JIT)
def _interpolate(values, shape, origin_m, inv_res, p, r):
    """``(dx, dy, dz, qw, qx, qy, qz)`` at position p[r]; values (n_points, 7) in grid C order."""
    nx, ny, nz = shape[0], shape[1], shape[2]
    ix, tx = _cell_fraction(p[r, 0], origin_m[0], inv_res, nx)
    iy, ty = _cell_fraction(p[r, 1], origin_m[1], inv_res, ny)
    iz, tz = _cell_fraction(p[r, 2], origin_m[2], inv_res, nz)
    sx, sy = ny * nz, nz
    b = ix * sx + iy * sy + iz
    e, _ = _chain(_row(values, b), _row(values, b + 1), _row(values, b + sy), _row(values, b + sy + 1),
                  _row(values, b + sx), _row(values, b + sx + 1), _row(values, b + sx + sy),
                  _row(values, b + sx + sy + 1), tx, ty, tz, False)
    return e


@numba.njit(inline="always", **_JIT)
def _scratch():
    """Per-thread buffers of one block: fractions, base rows, corners, wide flags, results."""
    return (np.empty((3, BLOCK)), np.empty(BLOCK, dtype=np.int64), np.empty((8, 7, BLOCK)),
            np.empty(BLOCK, dtype=np.bool_), np.empty((7, BLOCK)))


@numba.njit(inline="always", **_JIT)
def _interpolate_block(values, shape, origin_m, inv_res, position_m, r0, scratch):
    """Corrections of readings r0 .. r0 + BLOCK - 1 (or to the end) into scratch's e (7, BLOCK).

    Returns the number of readings done. Arguments as in :func:`interpolate_slerp`.
    """
    frac, base, c, wide, e = scratch
    m = min(BLOCK, position_m.shape[0] - r0)
    nx, ny, nz = shape[0], shape[1], shape[2]
    sx, sy = ny * nz, nz
    for i in range(m):
        ix, tx = _cell_fraction(position_m[r0 + i, 0], origin_m[0], inv_res, nx)
        iy, ty = _cell_fraction(position_m[r0 + i, 1], origin_m[1], inv_res, ny)
        iz, tz = _cell_fraction(position_m[r0 + i, 2], origin_m[2], inv_res, nz)
        base[i] = ix * sx + iy * sy + iz
        frac[0, i], frac[1, i], frac[2, i] = tx, ty, tz
    for i in range(m):
        for k in range(8):  # corner k = 4bx + 2by + bz
            row = base[i] + (k >> 2) * sx + ((k >> 1) & 1) * sy + (k & 1)
            for j in range(7):
                c[k, j, i] = values[row, j]
    any_wide = False
    for i in range(m):
        v, u = _chain(_lane(c, 0, i), _lane(c, 1, i), _lane(c, 2, i), _lane(c, 3, i), _lane(c, 4, i),
                      _lane(c, 5, i), _lane(c, 6, i), _lane(c, 7, i), frac[0, i], frac[1, i], frac[2, i], True)
        wide[i] = u > SERIES_MAX_U
        any_wide |= wide[i]
        for j in range(7):
            e[j, i] = v[j]
    if any_wide:
        for i in range(m):
            if wide[i]:
                v = _interpolate(values, shape, origin_m, inv_res, position_m, r0 + i)
                for j in range(7):
                    e[j, i] = v[j]
    return m


@numba.njit(inline="always", **_JIT)
def _compose(m, err, local):
    """Measured quaternion m with the error err: m × err if local, else err × m (wxyz tuples)."""
    w1, x1, y1, z1 = m if local else err
    w2, x2, y2, z2 = err if local else m
    return (w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2)


@numba.njit(**_JIT)
def _interpolate_blocks(values, shape, origin_m, inv_res, position_m, out, blk0, blk1):
    """Blocks blk0 .. blk1 - 1 of :func:`interpolate_slerp`."""
    scratch = _scratch()
    e = scratch[4]
    for blk in range(blk0, blk1):
        r0 = blk * BLOCK
        for i in range(_interpolate_block(values, shape, origin_m, inv_res, position_m, r0, scratch)):
            for j in range(7):
                out[r0 + i, j] = e[j, i]


@numba.njit(**_JIT)
def _correct_blocks(values, shape, origin_m, inv_res, position_m, quat_wxyz, local, out_p, out_q, blk0, blk1):
    """Blocks blk0 .. blk1 - 1 of :func:`correct_slerp`."""
    scratch = _scratch()
    e = scratch[4]
    for blk in range(blk0, blk1):
        r0 = blk * BLOCK
        for i in range(_interpolate_block(values, shape, origin_m, inv_res, position_m, r0, scratch)):
            r = r0 + i
            for j in range(3):
                out_p[r, j] = position_m[r, j] + e[j, i]
            c = _compose((quat_wxyz[r, 0], quat_wxyz[r, 1], quat_wxyz[r, 2], quat_wxyz[r, 3]),
                         (e[3, i], e[4, i], e[5, i], e[6, i]), local)
            for j in range(4):
                out_q[r, j] = c[j]


@numba.njit(inline="always", **_JIT)
def _blocks(n):
    return (n + BLOCK - 1) // BLOCK


@numba.njit(inline="always", **_JIT)
def _chunks(n):
    """Number of CHUNK_BLOCKS-block pieces of n readings (the unit a thread takes)."""
    return (_blocks(n) + CHUNK_BLOCKS - 1) // CHUNK_BLOCKS


@numba.njit(**_JIT)
def _interpolate_serial(values, shape, origin_m, inv_res, position_m, out):
    _interpolate_blocks(values, shape, origin_m, inv_res, position_m, out, 0, _blocks(position_m.shape[0]))


@numba.njit(parallel=True, **_JIT)
def _interpolate_parallel(values, shape, origin_m, inv_res, position_m, out):
    nb = _blocks(position_m.shape[0])
    for ch in numba.prange(_chunks(position_m.shape[0])):
        _interpolate_blocks(values, shape, origin_m, inv_res, position_m, out,
                            ch * CHUNK_BLOCKS, min(nb, (ch + 1) * CHUNK_BLOCKS))


@numba.njit(**_JIT)
def _correct_serial(values, shape, origin_m, inv_res, position_m, quat_wxyz, local, out_p, out_q):
    _correct_blocks(values, shape, origin_m, inv_res, position_m, quat_wxyz, local, out_p, out_q,
                    0, _blocks(position_m.shape[0]))


@numba.njit(parallel=True, **_JIT)
def _correct_parallel(values, shape, origin_m, inv_res, position_m, quat_wxyz, local, out_p, out_q):
    nb = _blocks(position_m.shape[0])
    for ch in numba.prange(_chunks(position_m.shape[0])):
        _correct_blocks(values, shape, origin_m, inv_res, position_m, quat_wxyz, local, out_p, out_q,
                        ch * CHUNK_BLOCKS, min(nb, (ch + 1) * CHUNK_BLOCKS))


def _threaded(n: int) -> bool:
    return n >= PARALLEL_MIN and numba.get_num_threads() > 1


def interpolate_slerp(values, shape, origin_m, inv_res, position_m, out) -> None:
    """Fill out (N, 7) with the corrections at positions (N, 3), transmitter frame, metres.

    ``values`` (nx·ny·nz, 7) C-contiguous float64 grid rows ``(dx, dy, dz, qw, qx, qy, qz)``;
    ``shape`` (3,) int64; ``origin_m`` (3,); ``inv_res`` = 1 / grid spacing in 1/m.
    Batches of at least :data:`PARALLEL_MIN` readings use numba's thread count.
    """
    kernel = _interpolate_parallel if _threaded(len(position_m)) else _interpolate_serial
    kernel(values, shape, origin_m, inv_res, position_m, out)


def correct_slerp(values, shape, origin_m, inv_res, position_m, quat_wxyz, local, out_p, out_q) -> None:
    """Corrected positions (N, 3) and quaternions (N, 4, wxyz) into out_p, out_q.

    Table arguments as in :func:`interpolate_slerp`. ``local``: the error multiplies on
    the right (measured × error), else on the left. The product is not renormalised.
    """
    kernel = _correct_parallel if _threaded(len(position_m)) else _correct_serial
    kernel(values, shape, origin_m, inv_res, position_m, quat_wxyz, local, out_p, out_q)
