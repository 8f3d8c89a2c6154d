"""Undoing the measurement model for a reading: the true pose whose predicted measurement the
device's solver would have reported as the reading.

The device reported ``(p_m, R_m)``, the stationary point of ``|M - R^T T(p)|²``: its residual
is orthogonal to the ideal model's tangent space there, ``A (M - R_m^T T(p_m)) = 0`` with
``A = (J^T J)^{-1} J^T`` (:func:`~arreg.calib.physics.measurement_model.solver_step_operator`).
The corrected pose ``(p, R)`` solves the same six equations with ``M = M(θ; p, R)``, the
model's prediction. From ``(p_m, R_m)`` the chord method (the 6×6 Jacobian ``A J_M`` taken
once, at the start) converges linearly at the rate of the Jacobian's change over the
correction, about 1e-2 per step (``ITERATIONS`` steps leave < 1 µm; a test pins it).

One reading is numba code (the 9×6 Jacobians and 6×6 solves in scalar loops): numpy's call
overhead on 3×3 matrices would cost more than the arithmetic, and a reading must take ≤ 100 µs
through the Python API (``benchmarks/bench_physics.py``).
"""
from __future__ import annotations

import numba
import numpy as np

from arreg.calib.physics.measurement_model import MeasurementParams

ITERATIONS = 6
_FD_STEP = 1e-6  # relative finite-difference step for the field's position derivative
_JIT = {"cache": True, "nogil": True, "fastmath": False}


@numba.njit(inline="always", **_JIT)
def _tensor(dx, dy, dz, out):
    """``T(d)`` into ``out`` (3, 3)."""
    r2 = dx * dx + dy * dy + dz * dz
    inv5 = 3.0 / (r2 * r2 * np.sqrt(r2))
    inv3 = 1.0 / (r2 * np.sqrt(r2))
    d = (dx, dy, dz)
    for i in range(3):
        for j in range(3):
            out[i, j] = d[i] * d[j] * inv5
        out[i, i] -= inv3


@numba.njit(**_JIT)
def _field(p0, p1, p2, g, image, sz, out):
    """Modelled field matrix (3, 3) at one position: ``T(p) G + T(p - s) image``."""
    t = np.empty((3, 3))
    ts = np.empty((3, 3))
    _tensor(p0, p1, p2, t)
    _tensor(p0, p1, p2 - sz, ts)
    for i in range(3):
        for j in range(3):
            out[i, j] = (t[i, 0] * g[0, j] + t[i, 1] * g[1, j] + t[i, 2] * g[2, j]
                         + ts[i, 0] * image[0, j] + ts[i, 1] * image[1, j] + ts[i, 2] * image[2, j])


@numba.njit(**_JIT)
def _predict(p, r, c, g, image, sz, field, out9):
    """``M = C R^T F(p)`` flattened row-major into ``out9``; ``field`` (3, 3) receives F(p)."""
    _field(p[0], p[1], p[2], g, image, sz, field)
    for i in range(3):
        for j in range(3):
            acc = 0.0
            for a in range(3):
                # (C R^T)_ia = sum_b C_ib R_ab
                cr = c[i, 0] * r[a, 0] + c[i, 1] * r[a, 1] + c[i, 2] * r[a, 2]
                acc += cr * field[a, j]
            out9[3 * i + j] = acc


@numba.njit(**_JIT)
def _rodrigues(v0, v1, v2, out):
    """``exp([v]x)`` into ``out`` (3, 3)."""
    th2 = v0 * v0 + v1 * v1 + v2 * v2
    th = np.sqrt(th2)
    if th < 1e-8:
        a, b = 1.0 - th2 / 6.0, 0.5 - th2 / 24.0
    else:
        a, b = np.sin(th) / th, (1.0 - np.cos(th)) / th2
    k = ((0.0, -v2, v1), (v2, 0.0, -v0), (-v1, v0, 0.0))
    for i in range(3):
        for j in range(3):
            kk = k[i][0] * k[0][j] + k[i][1] * k[1][j] + k[i][2] * k[2][j]
            out[i, j] = a * k[i][j] + b * kk
        out[i, i] += 1.0


@numba.njit(**_JIT)
def _matrix_from_quat(q, out):
    w, x, y, z = q[0], q[1], q[2], q[3]
    n = 1.0 / np.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w * n, x * n, y * n, z * n
    out[0, 0], out[0, 1], out[0, 2] = 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)
    out[1, 0], out[1, 1], out[1, 2] = 2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)
    out[2, 0], out[2, 1], out[2, 2] = 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)


@numba.njit(**_JIT)
def _quat_from_matrix(m, out):
    """Unit quaternion (w >= 0) of a rotation matrix, the largest-pivot branch (Shepperd)."""
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr >= m[0, 0] and tr >= m[1, 1] and tr >= m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + tr)
        w, x, y, z = 0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s
    elif m[0, 0] >= m[1, 1] and m[0, 0] >= m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        w, x, y, z = (m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s
    elif m[1, 1] >= m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        w, x, y, z = (m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s
    else:
        s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        w, x, y, z = (m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s
    n = 1.0 / np.sqrt(w * w + x * x + y * y + z * z)
    if w < 0:
        n = -n
    out[0], out[1], out[2], out[3] = w * n, x * n, y * n, z * n


@numba.njit(**_JIT)
def _solve6(a, b):
    """Solve ``a x = b`` for (6, 6) ``a`` and (6, K) ``b`` by Gaussian elimination with partial
    pivoting (both overwritten; the answer is left in ``b``)."""
    n, k = 6, b.shape[1]
    for col in range(n):
        piv = col
        for row in range(col + 1, n):
            if abs(a[row, col]) > abs(a[piv, col]):
                piv = row
        if piv != col:
            for j in range(n):
                a[col, j], a[piv, j] = a[piv, j], a[col, j]
            for j in range(k):
                b[col, j], b[piv, j] = b[piv, j], b[col, j]
        inv = 1.0 / a[col, col]
        for row in range(col + 1, n):
            f = a[row, col] * inv
            if f != 0.0:
                for j in range(col, n):
                    a[row, j] -= f * a[col, j]
                for j in range(k):
                    b[row, j] -= f * b[col, j]
    for col in range(n - 1, -1, -1):
        inv = 1.0 / a[col, col]
        for j in range(k):
            acc = b[col, j]
            for m in range(col + 1, n):
                acc -= a[col, m] * b[m, j]
            b[col, j] = acc * inv


@numba.njit(**_JIT)
def invert_one(position_m, quat_wxyz, c, g, image, sz, iterations, out_p, out_q):
    """The corrected pose (``out_p`` (3,) m, ``out_q`` (4,) wxyz) of one reported pose.

    ``c``, ``g`` (3, 3) the receiver and transmitter coil matrices, ``image`` (3, 3) the floor
    image's moment matrix at ``(0, 0, sz)``.
    """
    rm = np.empty((3, 3))
    _matrix_from_quat(quat_wxyz, rm)
    pm = np.empty(3)
    pm[:] = position_m
    # the ideal model's matrix and Jacobian (9, 6) at the reported pose
    t = np.empty((3, 3))
    ideal = np.empty((3, 3))
    jac = np.zeros((9, 6))
    dx, dy, dz = pm[0], pm[1], pm[2]
    r2 = dx * dx + dy * dy + dz * dz
    r = np.sqrt(r2)
    _tensor(dx, dy, dz, t)
    d = (dx, dy, dz)
    inv5, inv7 = 1.0 / (r2 * r2 * r), 1.0 / (r2 * r2 * r2 * r)
    for i in range(3):
        for j in range(3):
            acc = 0.0
            for a in range(3):
                acc += rm[a, i] * t[a, j]
            ideal[i, j] = acc
    for k in range(3):
        dt = np.empty((3, 3))
        for a in range(3):
            for b in range(3):
                v = -15.0 * d[a] * d[b] * d[k] * inv7
                if a == k:
                    v += 3.0 * d[b] * inv5
                if b == k:
                    v += 3.0 * d[a] * inv5
                if a == b:
                    v += 3.0 * d[k] * inv5
                dt[a, b] = v
        for i in range(3):
            for j in range(3):
                acc = 0.0
                for a in range(3):
                    acc += rm[a, i] * dt[a, j]
                jac[3 * i + j, k] = acc
    # d/dδ_k of R^T X = -[e_k]x R^T X, with ([e_k]x Y)_ij = eps_{i k l}... written out per k
    for j in range(3):
        # k = 0: rows (1, 2) of -[e0]x Y: row1 = Y2, row2 = -Y1
        jac[3 + j, 3] = ideal[2, j]
        jac[6 + j, 3] = -ideal[1, j]
        # k = 1: row0 = -Y2, row2 = Y0
        jac[j, 4] = -ideal[2, j]
        jac[6 + j, 4] = ideal[0, j]
        # k = 2: row0 = Y1, row1 = -Y0
        jac[j, 5] = ideal[1, j]
        jac[3 + j, 5] = -ideal[0, j]
    # A = (J^T J)^-1 J^T  (6, 9)
    jtj = np.empty((6, 6))
    amat = np.empty((6, 9))
    for a in range(6):
        for b in range(6):
            acc = 0.0
            for m in range(9):
                acc += jac[m, a] * jac[m, b]
            jtj[a, b] = acc
        for m in range(9):
            amat[a, m] = jac[m, a]
    _solve6(jtj, amat)
    # the model's Jacobian (9, 6) at the reported pose: position by finite differences, rotation exact
    field = np.empty((3, 3))
    base = np.empty(9)
    shifted = np.empty(9)
    jm = np.empty((9, 6))
    _predict(pm, rm, c, g, image, sz, field, base)
    h = _FD_STEP * r
    for k in range(3):
        pk = pm.copy()
        pk[k] += h
        _predict(pk, rm, c, g, image, sz, np.empty((3, 3)), shifted)
        for m in range(9):
            jm[m, k] = (shifted[m] - base[m]) / h
    # C R^T F rotated: d/dδ_k (C exp(-[δ]x) R^T F) = -C [e_k]x R^T F
    rtf = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            rtf[i, j] = rm[0, i] * field[0, j] + rm[1, i] * field[1, j] + rm[2, i] * field[2, j]
    for k in range(3):
        ek = np.zeros((3, 3))
        if k == 0:
            ek[1, 2], ek[2, 1] = -1.0, 1.0
        elif k == 1:
            ek[0, 2], ek[2, 0] = 1.0, -1.0
        else:
            ek[0, 1], ek[1, 0] = -1.0, 1.0
        for i in range(3):
            for j in range(3):
                acc = 0.0
                for a in range(3):
                    for b in range(3):
                        acc += c[i, a] * ek[a, b] * rtf[b, j]
                jm[3 * i + j, 3 + k] = -acc
    # chord matrix K = (A J_M)^-1 A  (6, 9)
    ajm = np.empty((6, 6))
    kmat = amat.copy()
    for a in range(6):
        for b in range(6):
            acc = 0.0
            for m in range(9):
                acc += amat[a, m] * jm[m, b]
            ajm[a, b] = acc
    _solve6(ajm, kmat)
    # iterate x <- x - K (M(x) - M_m), from the reported pose
    p = pm.copy()
    rr = rm.copy()
    pred = base.copy()
    rot = np.empty((3, 3))
    for it in range(iterations):
        if it > 0:
            _predict(p, rr, c, g, image, sz, field, pred)
        step = np.zeros(6)
        for a in range(6):
            acc = 0.0
            for i in range(3):
                for j in range(3):
                    acc += kmat[a, 3 * i + j] * (pred[3 * i + j] - ideal[i, j])
            step[a] = acc
        p[0] -= step[0]
        p[1] -= step[1]
        p[2] -= step[2]
        _rodrigues(-step[3], -step[4], -step[5], rot)
        nr = np.empty((3, 3))
        for i in range(3):
            for j in range(3):
                nr[i, j] = rr[i, 0] * rot[0, j] + rr[i, 1] * rot[1, j] + rr[i, 2] * rot[2, j]
        rr = nr
    out_p[:] = p
    _quat_from_matrix(rr, out_q)


@numba.njit(**_JIT)
def invert_batch(position_m, quat_wxyz, c, g, image, sz, iterations, out_p, out_q):
    """:func:`invert_one` for (N, 3), (N, 4) readings."""
    for n in range(position_m.shape[0]):
        invert_one(position_m[n], quat_wxyz[n], c, g, image, sz, iterations, out_p[n], out_q[n])


class PoseInverter:
    """θ in the kernels' form, and the corrected poses of readings under it."""

    def __init__(self, params: MeasurementParams, iterations: int = ITERATIONS):
        self.c = np.ascontiguousarray(params.receiver_matrix, float)
        self.g = np.ascontiguousarray(params.transmitter_matrix, float)
        self.image = np.ascontiguousarray(params.image_moment(), float)
        self.sz = float(params.image_position_m()[2])
        self.iterations = int(iterations)

    def invert(self, position_m: np.ndarray, quat_wxyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Corrected (N, 3) m, (N, 4) wxyz of reported poses (N, 3), (N, 4)."""
        p = np.ascontiguousarray(position_m, float).reshape(-1, 3)
        q = np.ascontiguousarray(quat_wxyz, float).reshape(-1, 4)
        out_p, out_q = np.empty_like(p), np.empty_like(q)
        invert_batch(p, q, self.c, self.g, self.image, self.sz, self.iterations, out_p, out_q)
        return out_p, out_q

    def invert_one(self, position_m: np.ndarray, quat_wxyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        out_p, out_q = np.empty(3), np.empty(4)
        invert_one(position_m, quat_wxyz, self.c, self.g, self.image, self.sz, self.iterations, out_p, out_q)
        return out_p, out_q
