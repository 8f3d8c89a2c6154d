"""Jitted per-reading kernel of the LUT batch path (paper §4.3, issue 4 §6).

Per reading it does what :meth:`CellTable.interpolate_numpy` does in vectorised numpy,
in float64: the same cell lookup with clamping to the grid's box, trilinear position,
and the paper's 4 + 2 + 1 slerps (x, then y, then z) of the 8 corner orientation errors
along the shorter arc. A corner row and every intermediate 7-vector is a tuple, so they
live in registers: no gather into temporaries, which is what bounds the numpy path.

Compiled with ``cache=True`` (machine code kept in ``__pycache__``), so only the first
run on a machine pays the compile time; ``error_model="numpy"`` drops Python's
division-by-zero checks from the inner loop (the divisor here is never 0).
"""
from __future__ import annotations

import math

import numba

TINY = 1e-30  # keeps sin(t·θ)/sin(θ) finite (= t) when two corners are equal
# Below this angle between two blended quaternions the slerp weights come from a series
# (relative error < 1e-11); wider pairs use the trig formula.
SERIES_MAX_RAD = 0.1
SERIES_MAX_U = 1.0 - math.cos(SERIES_MAX_RAD)

_JIT = dict(cache=True, fastmath=False, nogil=True, error_model="numpy")


@numba.njit(inline="always", **_JIT)
def _series(t):
    """``(t, t(1-t²)/6, t(7-10t²+3t⁴)/360)``: sin(tθ)/sin θ = t + x·[1] + x²·[2] for x = θ²."""
    t2 = t * t
    return t, t * (1.0 - t2) * (1.0 / 6.0), t * (7.0 + t2 * (3.0 * t2 - 10.0)) * (1.0 / 360.0)


@numba.njit(inline="always", **_JIT)
def _blend(a, b, wt, ws):
    """Lerp entries 0-2 and shorter-arc slerp entries 3-6 of 7-tuples a, b.

    ``wt``, ``ws``: :func:`_series` of t and of 1 - t. θ² comes from u = 1 - |cos θ| by
    the acos² series to u⁴ (< 1e-10 relative at 0.1 rad); wider pairs use the trig form.
    """
    t = wt[0]
    d = a[3] * b[3] + a[4] * b[4] + a[5] * b[5] + a[6] * b[6]
    u = 1.0 - abs(d)
    if u <= SERIES_MAX_U:
        x = u * (2.0 + u * (1.0 / 3.0 + u * (8.0 / 45.0 + u * (4.0 / 35.0))))
        w0 = ws[0] + x * (ws[1] + x * ws[2])
        w1 = t + x * (wt[1] + x * wt[2])
    else:
        theta = math.acos(min(abs(d), 1.0)) + TINY
        inv = 1.0 / math.sin(theta)
        w0 = math.sin(ws[0] * theta) * inv
        w1 = math.sin(t * theta) * inv
    w1 = math.copysign(w1, d)
    return (a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), a[2] + t * (b[2] - a[2]),
            w0 * a[3] + w1 * b[3], w0 * a[4] + w1 * b[4], w0 * a[5] + w1 * b[5], w0 * a[6] + w1 * b[6])


@numba.njit(inline="always", **_JIT)
def _row(values, i):
    return values[i, 0], values[i, 1], values[i, 2], values[i, 3], values[i, 4], values[i, 5], values[i, 6]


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
def _interpolate(values, shape, origin_m, inv_res, p, r):
    """``(dx, dy, dz, qw, qx, qy, qz)`` at position p[r]; values (n_points, 7) in grid C order."""
    nx, ny, nz = shape[0], shape[1], shape[2]
    ix, tx = _cell_fraction(p[r, 0], origin_m[0], inv_res, nx)
    iy, ty = _cell_fraction(p[r, 1], origin_m[1], inv_res, ny)
    iz, tz = _cell_fraction(p[r, 2], origin_m[2], inv_res, nz)
    sx, sy = ny * nz, nz
    b = ix * sx + iy * sy + iz
    wx, vx = _series(tx), _series(1.0 - tx)
    wy, vy = _series(ty), _series(1.0 - ty)
    wz, vz = _series(tz), _series(1.0 - tz)
    # Corner (bx, by, bz) is row b + bx*sx + by*sy + bz: 4 slerps along x, 2 along y, 1 along z.
    c00 = _blend(_row(values, b), _row(values, b + sx), wx, vx)
    c01 = _blend(_row(values, b + 1), _row(values, b + sx + 1), wx, vx)
    c10 = _blend(_row(values, b + sy), _row(values, b + sx + sy), wx, vx)
    c11 = _blend(_row(values, b + sy + 1), _row(values, b + sx + sy + 1), wx, vx)
    return _blend(_blend(c00, c10, wy, vy), _blend(c01, c11, wy, vy), wz, vz)


@numba.njit(**_JIT)
def interpolate_slerp(values, shape, origin_m, inv_res, position_m, out):
    """Fill out (N, 7) with the corrections at positions (N, 3), transmitter frame, metres.

    ``values`` (nx·ny·nz, 7) grid rows ``(dx, dy, dz, qw, qx, qy, qz)``; ``shape`` (3,) ints;
    ``origin_m`` (3,); ``inv_res`` = 1 / grid spacing in 1/m.
    """
    for r in range(position_m.shape[0]):
        e = _interpolate(values, shape, origin_m, inv_res, position_m, r)
        for j in range(7):
            out[r, j] = e[j]


@numba.njit(**_JIT)
def correct_slerp(values, shape, origin_m, inv_res, position_m, quat_wxyz, local, out_p, out_q):
    """Corrected positions (N, 3) and quaternions (N, 4, wxyz) into out_p, out_q.

    Table arguments as in :func:`interpolate_slerp`. ``local``: the error multiplies on
    the right (measured × error), else on the left. The product is not renormalised.
    """
    for r in range(position_m.shape[0]):
        e = _interpolate(values, shape, origin_m, inv_res, position_m, r)
        for j in range(3):
            out_p[r, j] = position_m[r, j] + e[j]
        m = quat_wxyz[r, 0], quat_wxyz[r, 1], quat_wxyz[r, 2], quat_wxyz[r, 3]
        w1, x1, y1, z1 = m if local else (e[3], e[4], e[5], e[6])
        w2, x2, y2, z2 = (e[3], e[4], e[5], e[6]) if local else m
        out_q[r, 0] = w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2
        out_q[r, 1] = w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2
        out_q[r, 2] = w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2
        out_q[r, 3] = w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2
