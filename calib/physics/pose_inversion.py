"""Undoing the measurement model for a reading: the true pose whose predicted measurement the
device's solver would have reported as the reading.

The device reported ``(p_m, R_m)``, the stationary point of ``|M - R^T T(p)|²``: its residual
is orthogonal to the ideal model's tangent space there, ``A (M - R_m^T T(p_m)) = 0`` with
``A = (J^T J)^{-1} J^T`` (:func:`~arreg.calib.physics.measurement_model.solver_step_operator`).
The corrected pose ``(p, R)`` solves the same six equations with ``M = M(θ; p, R)``, the
model's prediction: Newton's method from ``(p_m, R_m)`` (the 6×6 Jacobian ``A J_M``, the
position columns by finite differences), each step limited like the device's own solver's and
halved until the equations' residual decreases. The chord method (the Jacobian taken once)
diverged where a strong near floor makes corrections of 0.1–0.5 m; this converges there to
< 1 µm in 8 steps with the model exact (a test pins it).

One reading is numba code (the 9×6 Jacobians and 6×6 solves in scalar loops): numpy's call
overhead on 3×3 matrices would cost more than the arithmetic, and a reading must take ≤ 100 µs
through the Python API (``benchmarks/bench_physics.py``).
"""
from __future__ import annotations

import numba
import numpy as np

from arreg.calib.physics.measurement_model import MeasurementParams

ITERATIONS = 8
TOLERANCE_M = 1e-9  # a step below this (m, and rad) has converged
_FD_STEP = 1e-6  # relative finite-difference step for the field's position derivative
# numpy's error model: a division by zero (a reading at the floor image's point) gives inf/NaN,
# which the caller sees as not converged, instead of raising
_JIT = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}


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
def _field(p0, p1, p2, g, image, sz, bg, out):
    """Modelled field matrix (3, 3) at one position: ``T(p) G + T(p - s) image + B_0 + Σ p_k B_k``."""
    t = np.empty((3, 3))
    ts = np.empty((3, 3))
    _tensor(p0, p1, p2, t)
    _tensor(p0, p1, p2 - sz, ts)
    for i in range(3):
        for j in range(3):
            out[i, j] = (t[i, 0] * g[0, j] + t[i, 1] * g[1, j] + t[i, 2] * g[2, j]
                         + ts[i, 0] * image[0, j] + ts[i, 1] * image[1, j] + ts[i, 2] * image[2, j]
                         + bg[0, i, j] + p0 * bg[1, i, j] + p1 * bg[2, i, j] + p2 * bg[3, i, j])


@numba.njit(**_JIT)
def _predict(p, r, c, g, image, sz, bg, field, out9):
    """``M = C R^T F(p)`` flattened row-major into ``out9``; ``field`` (3, 3) receives F(p)."""
    _field(p[0], p[1], p[2], g, image, sz, bg, field)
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
def invert_one(position_m, quat_wxyz, c, g, image, sz, bg, iterations, out_p, out_q):
    """The corrected pose (``out_p`` (3,) m, ``out_q`` (4,) wxyz) of one reported pose; True
    when Newton's method converged within ``iterations`` steps.

    ``c``, ``g`` (3, 3) the receiver and transmitter coil matrices, ``image`` (3, 3) the floor
    image's moment matrix at ``(0, 0, sz)``, ``bg`` (4, 3, 3) the background field's ``B_0, B_x, B_y, B_z``.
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
    # d/dδ_k of R^T X = -[e_k]x R^T X, written out per k (Y = R^T T, rows Y0, Y1, Y2)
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
    # Newton from the reported pose on g(x) = A (M(x) - M_m), each step limited like the
    # device's own solver's (a quarter of the range, 0.3 rad) and halved until |g| decreases
    p = pm.copy()
    rr = rm.copy()
    pred = np.empty(9)
    field = np.empty((3, 3))
    _predict(p, rr, c, g, image, sz, bg, field, pred)
    gnorm = _g_norm(amat, pred, ideal)
    trial_p = np.empty(3)
    trial_r = np.empty((3, 3))
    trial_pred = np.empty(9)
    converged = False
    for _ in range(iterations):
        step = _newton_step(p, rr, c, g, image, sz, bg, field, pred, amat, ideal)
        sp = np.sqrt(step[0] ** 2 + step[1] ** 2 + step[2] ** 2)
        sr = np.sqrt(step[3] ** 2 + step[4] ** 2 + step[5] ** 2)
        shrink = min(1.0, 0.25 * np.sqrt(p[0] ** 2 + p[1] ** 2 + p[2] ** 2) / (sp + 1e-300), 0.3 / (sr + 1e-300))
        for _half in range(8):
            _apply_step(p, rr, step, shrink, trial_p, trial_r)
            _predict(trial_p, trial_r, c, g, image, sz, bg, field, trial_pred)
            trial_norm = _g_norm(amat, trial_pred, ideal)
            if trial_norm < gnorm or sp * shrink < TOLERANCE_M:
                break
            shrink *= 0.5
        p[:] = trial_p
        rr[:, :] = trial_r
        pred[:] = trial_pred
        gnorm = trial_norm
        if sp * shrink < TOLERANCE_M and sr * shrink < TOLERANCE_M:
            converged = True
            break
    out_p[:] = p
    _quat_from_matrix(rr, out_q)
    finite = np.isfinite(gnorm) and np.all(np.isfinite(out_p)) and np.all(np.isfinite(out_q))
    return finite and (converged or gnorm < TOLERANCE_M)


@numba.njit(**_JIT)
def _g_norm(amat, pred, ideal):
    """|A (M - M_m)| with position rows in m and rotation rows in rad."""
    total = 0.0
    for a in range(6):
        acc = 0.0
        for i in range(3):
            for j in range(3):
                acc += amat[a, 3 * i + j] * (pred[3 * i + j] - ideal[i, j])
        total += acc * acc
    return np.sqrt(total)


@numba.njit(**_JIT)
def _apply_step(p, rr, step, shrink, out_p, out_r):
    """``p - shrink·step[:3]``, ``R exp(-shrink·[step[3:]]x)``."""
    for k in range(3):
        out_p[k] = p[k] - shrink * step[k]
    rot = np.empty((3, 3))
    _rodrigues(-shrink * step[3], -shrink * step[4], -shrink * step[5], rot)
    for i in range(3):
        for j in range(3):
            out_r[i, j] = rr[i, 0] * rot[0, j] + rr[i, 1] * rot[1, j] + rr[i, 2] * rot[2, j]


@numba.njit(**_JIT)
def _newton_step(p, rr, c, g, image, sz, bg, field, pred, amat, ideal):
    """``(A J_M)^-1 A (M(x) - M_m)`` (6,) at the pose (p, R) whose prediction is ``pred`` and field ``field``."""
    jm = np.empty((9, 6))
    shifted = np.empty(9)
    scratch = np.empty((3, 3))
    h = _FD_STEP * np.sqrt(p[0] ** 2 + p[1] ** 2 + p[2] ** 2)
    for k in range(3):
        pk = p.copy()
        pk[k] += h
        _predict(pk, rr, c, g, image, sz, bg, scratch, shifted)
        for m in range(9):
            jm[m, k] = (shifted[m] - pred[m]) / h
    # d/dδ_k (C exp(-[δ]x) R^T F) = -C [e_k]x R^T F
    rtf = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            rtf[i, j] = rr[0, i] * field[0, j] + rr[1, i] * field[1, j] + rr[2, i] * field[2, j]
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
    ajm = np.empty((6, 6))
    for a in range(6):
        for b in range(6):
            acc = 0.0
            for m in range(9):
                acc += amat[a, m] * jm[m, b]
            ajm[a, b] = acc
    rhs = np.empty((6, 1))
    for a in range(6):
        acc = 0.0
        for i in range(3):
            for j in range(3):
                acc += amat[a, 3 * i + j] * (pred[3 * i + j] - ideal[i, j])
        rhs[a, 0] = acc
    _solve6(ajm, rhs)
    return rhs[:, 0].copy()


@numba.njit(**_JIT)
def invert_batch(position_m, quat_wxyz, c, g, image, sz, bg, iterations, out_p, out_q, converged):
    """:func:`invert_one` for (N, 3), (N, 4) readings; ``converged`` (N,) receives its flags."""
    for n in range(position_m.shape[0]):
        converged[n] = invert_one(position_m[n], quat_wxyz[n], c, g, image, sz, bg, iterations, out_p[n], out_q[n])


class PoseInverter:
    """θ in the kernels' form, and the corrected poses of readings under it.

    A reading whose inversion does not converge (far outside where the model holds: the
    equations then have no solution near the reading) keeps its reported pose, so the
    physics stage never moves a reading somewhere arbitrary; :attr:`last_unconverged`
    counts them for the last batch.
    """

    def __init__(self, params: MeasurementParams, iterations: int = ITERATIONS):
        self.c = np.ascontiguousarray(params.receiver_matrix, float)
        self.g = np.ascontiguousarray(params.transmitter_matrix, float)
        self.image = np.ascontiguousarray(params.image_moment(), float)
        self.sz = float(params.image_position_m()[2])
        self.bg = np.ascontiguousarray(params.background, float).reshape(4, 3, 3)
        self.iterations = int(iterations)
        self.last_unconverged = 0

    def invert(self, position_m: np.ndarray, quat_wxyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Corrected (N, 3) m, (N, 4) wxyz of reported poses (N, 3), (N, 4)."""
        p = np.ascontiguousarray(position_m, float).reshape(-1, 3)
        q = np.ascontiguousarray(quat_wxyz, float).reshape(-1, 4)
        out_p, out_q = np.empty_like(p), np.empty_like(q)
        ok = np.empty(len(p), np.bool_)
        invert_batch(p, q, self.c, self.g, self.image, self.sz, self.bg, self.iterations, out_p, out_q, ok)
        out_p[~ok], out_q[~ok] = p[~ok], q[~ok]
        self.last_unconverged = int((~ok).sum())
        return out_p, out_q

    def invert_one(self, position_m: np.ndarray, quat_wxyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One reported pose (3,), (4,) -> corrected (3,), (4,)."""
        out_p, out_q = np.empty(3), np.empty(4)
        if invert_one(position_m, quat_wxyz, self.c, self.g, self.image, self.sz, self.bg, self.iterations, out_p, out_q):
            return out_p, out_q
        return np.array(position_m, float), np.array(quat_wxyz, float)
