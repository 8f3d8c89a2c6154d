"""Interpolating a correction table at measured positions (paper §4.3).

Position corrections are interpolated trilinearly from the 8 corners of the cell the
reading falls in. Orientation errors are interpolated by the paper's sequence of
spherical linear interpolations (Shoemake 1985): four along x, two along y, one along z.
Limits (the README's "Limits", tested in ``tests/calib/correction/test_limits.py``):

* outside the grid the reading is clamped to the grid's box, so the correction extends
  continuously (C0) outward: a reading beyond a face gets the correction of its nearest
  point on that face; the model's ``inside`` is False there (and in cells with a filled corner);
* a NaN coordinate gives a NaN correction (every path), never a number read from some cell;
* quaternion sign: corners are stored canonical (w >= 0) and each slerp takes the shorter
  arc, so q and -q give the same correction.

Two other corner rules the paper tried (and found to make no significant difference)
are offered: ``svd`` (SVD average of the corners' rotations with trilinear weights) and
``gaussian`` (positions and rotations averaged with Gaussian weights of the distance to
each corner; note this one is *not* C0 across cell faces).

The batch path with slerp corners runs a jitted per-reading loop in float64
(:mod:`lut_kernel`); :meth:`CellTable.interpolate_numpy` is the same computation in
vectorised numpy, kept as its reference. The single-reading path is plain Python ``math``
in float64 on the 8 corners (numpy's and numba's per-call overhead would dominate on one
point).
"""
from __future__ import annotations

import math

import numpy as np

from arreg.calib import rotations as rot
from arreg.calib.averaging import project_to_rotation
from arreg.calib.correction import lut_kernel
from arreg.calib.correction.lut_kernel import SERIES_MAX_U, TINY
from arreg.calib.correction.table_options import CORNER_MODES

CHUNK = 1 << 14


class CellTable:
    """Grid values packed for fast lookup: row g of ``values`` is ``(dx, dy, dz, qw, qx, qy, qz)``.

    Parameters
    ----------
    origin_m : (3,) position of grid point (0, 0, 0), transmitter frame.
    resolution_m : grid spacing.
    delta_m : (nx, ny, nz, 3) position corrections.
    error_quat_wxyz : (nx, ny, nz, 4) orientation errors, neighbouring entries in one hemisphere.
    """

    def __init__(self, origin_m, resolution_m, delta_m, error_quat_wxyz):
        self.shape = tuple(int(s) for s in delta_m.shape[:3])
        if min(self.shape) < 2:
            raise ValueError(f"grid needs at least 2 points along each axis, got {self.shape}")
        self.origin_m = np.asarray(origin_m, dtype=float)
        self.resolution_m = float(resolution_m)
        self.values = np.ascontiguousarray(np.concatenate(
            [delta_m.reshape(-1, 3), rot.canonical(error_quat_wxyz).reshape(-1, 4)], axis=1))
        nx, ny, nz = self.shape
        self.strides = (ny * nz, nz, 1)
        self.offsets = np.array([bx * ny * nz + by * nz + bz for bx in (0, 1) for by in (0, 1) for bz in (0, 1)])
        self._offsets_list = self.offsets.tolist()
        self._origin = self.origin_m.tolist()
        self._inv = 1.0 / self.resolution_m
        self._flat = memoryview(self.values.reshape(-1))  # slices -> lists without numpy indexing
        self._hi = np.array(self.shape, dtype=float) - 1.0
        self._hi_cell = np.array(self.shape, dtype=np.intp) - 2
        self._kernel_args = (self.values, np.array(self.shape, dtype=np.int64), self.origin_m, self._inv)

    # --- locating -------------------------------------------------------------------------
    def locate(self, position_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Flat index of each reading's cell corner (0,0,0), (N,), and its fractions t (N, 3)."""
        f = (position_m - self.origin_m) * self._inv
        hi = np.array(self.shape) - 1.0
        f = np.clip(f, 0.0, hi)
        i = np.minimum(np.floor(f), hi - 1.0)
        t = f - i  # NaN for a NaN coordinate, so what is read from corner 0 becomes NaN
        i = np.nan_to_num(i, nan=0.0).astype(np.intp)
        return i[:, 0] * self.strides[0] + i[:, 1] * self.strides[1] + i[:, 2], t

    def corners(self, position_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Corner values (N, 8, 7) in corner order (bx, by, bz) and fractions t (N, 3)."""
        base, t = self.locate(position_m)
        return self.values[base[:, None] + self.offsets], t

    # --- batch ----------------------------------------------------------------------------
    def interpolate(self, position_m: np.ndarray, mode: str = "slerp", sigma_m: float | None = None):
        """Deltas (N, 3) and error quaternions (N, 4) at measured positions (N, 3)."""
        p = np.asarray(position_m, dtype=float).reshape(-1, 3)
        if mode not in CORNER_MODES:
            raise ValueError(f"corner mode must be one of {', '.join(CORNER_MODES)}, got {mode!r}")
        out = np.empty((len(p), 7))
        if mode == "slerp":
            lut_kernel.interpolate_slerp(*self._kernel_args, np.ascontiguousarray(p), out)
        else:
            for start in range(0, len(p), CHUNK):
                out[start:start + CHUNK] = self._averaged_chunk(p[start:start + CHUNK], mode,
                                                                sigma_m or self.resolution_m)
        return out[:, :3], out[:, 3:]

    def interpolate_numpy(self, position_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`interpolate` with slerp corners in vectorised numpy (the kernel's reference)."""
        p = np.asarray(position_m, dtype=float).reshape(-1, 3)
        out = np.empty((len(p), 7))
        for start in range(0, len(p), CHUNK):
            out[start:start + CHUNK] = self._slerp_chunk(p[start:start + CHUNK]).T
        return out[:, :3], out[:, 3:]

    def _slerp_chunk(self, p: np.ndarray) -> np.ndarray:
        """(7, n) interpolated ``(dx, dy, dz, qw, qx, qy, qz)`` for positions (n, 3)."""
        f = p.T - self.origin_m[:, None]
        f *= self._inv
        np.clip(f, 0.0, self._hi[:, None], out=f)
        i = f.astype(np.intp)  # f >= 0, so truncation is floor
        np.minimum(i, self._hi_cell[:, None], out=i)
        f -= i
        base = i[0] * self.strides[0] + i[1] * self.strides[1] + i[2]
        c = np.ascontiguousarray(self.values[base[:, None] + self.offsets].transpose(1, 2, 0))  # corner, value, point
        # Corner order bx*4 + by*2 + bz, so each stage's pairs are the two contiguous halves:
        # x blends corners 0-3 with 4-7, y blends the results' 0-1 with 2-3, z 0 with 1.
        cx = _blend(c[:4], c[4:], _SlerpWeights(f[0]))
        cy = _blend(cx[:2], cx[2:], _SlerpWeights(f[1]))
        return _blend(cy[0], cy[1], _SlerpWeights(f[2]))

    def correct(self, position_m: np.ndarray, quat_wxyz: np.ndarray, local: bool) -> tuple[np.ndarray, np.ndarray]:
        """Corrected (N, 3) positions and (N, 4) quaternions (slerp corners), fused per reading.

        ``local``: the error multiplies on the right (measured × error), else on the left.
        """
        p = np.ascontiguousarray(position_m, dtype=float).reshape(-1, 3)
        q = np.ascontiguousarray(quat_wxyz, dtype=float).reshape(-1, 4)
        if len(p) != len(q):  # the kernel does not check bounds
            raise ValueError(f"{len(p)} positions but {len(q)} quaternions")
        out_p, out_q = np.empty_like(p), np.empty_like(q)
        lut_kernel.correct_slerp(*self._kernel_args, p, q, bool(local), out_p, out_q)
        return out_p, out_q

    def _averaged_chunk(self, p: np.ndarray, mode: str, sigma_m: float) -> np.ndarray:
        vals, t = self.corners(p)
        bits = np.array([[bx, by, bz] for bx in (0, 1) for by in (0, 1) for bz in (0, 1)], dtype=float)
        if mode == "svd":
            w = np.prod(np.where(bits[None] == 1, t[:, None, :], 1.0 - t[:, None, :]), axis=2)
        else:
            d2 = (((t[:, None, :] - bits[None]) * self.resolution_m) ** 2).sum(axis=2)
            w = np.exp(-0.5 * d2 / sigma_m ** 2)
            w /= w.sum(axis=1, keepdims=True)
        delta = np.einsum("nk,nkc->nc", w, vals[:, :, :3])
        mats = np.einsum("nk,nkij->nij", w, rot.matrix_from_quat(vals[:, :, 3:]))
        return np.concatenate([delta, rot.quat_from_matrix(project_to_rotation(mats))], axis=1)

    # --- one reading ----------------------------------------------------------------------
    def interpolate_one(self, x: float, y: float, z: float) -> list[float]:
        """``[dx, dy, dz, qw, qx, qy, qz]`` at one measured position (pure Python)."""
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
            return [math.nan] * 7  # like the batch path: NaN in, NaN out, never a table read
        nx, ny, nz = self.shape
        inv, o = self._inv, self._origin
        idx, frac = [], []
        for v, o_d, n in ((x, o[0], nx), (y, o[1], ny), (z, o[2], nz)):
            f = min(max((v - o_d) * inv, 0.0), n - 1.0)
            i = min(int(f), n - 2)
            idx.append(i)
            frac.append(f - i)
        base = idx[0] * self.strides[0] + idx[1] * self.strides[1] + idx[2]
        flat = self._flat
        c = [flat[7 * (base + off):7 * (base + off) + 7].tolist() for off in self._offsets_list]
        tx, ty, tz = frac
        cx = [_blend_one(c[k], c[k + 4], tx) for k in (0, 1, 2, 3)]
        cy = [_blend_one(cx[k], cx[k + 2], ty) for k in (0, 1)]
        return _blend_one(cy[0], cy[1], tz)


class _SlerpWeights:
    """Per-point pieces of the slerp weights for one interpolation parameter t (n,).

    With x = θ², ``sin(tθ)/sin θ = t + x·t(1-t²)/6 + x²·t(7-10t²+3t⁴)/360 + O(x³)``;
    the O(x³) term is below 1e-11 relative for θ <= 0.1 rad. The t-polynomials are the
    same for every blend along one axis, so they are computed once per axis.
    """

    def __init__(self, t: np.ndarray):
        s = 1.0 - t
        t2, s2 = t * t, s * s
        self.t, self.s = t, s
        self.t1, self.t2 = t * (1.0 - t2) * (1.0 / 6.0), t * (7.0 + t2 * (3.0 * t2 - 10.0)) * (1.0 / 360.0)
        self.s1, self.s2 = s * (1.0 - s2) * (1.0 / 6.0), s * (7.0 + s2 * (3.0 * s2 - 10.0)) * (1.0 / 360.0)


def _blend(a: np.ndarray, b: np.ndarray, w: _SlerpWeights) -> np.ndarray:
    """Lerp values 0-2 (positions) and slerp values 3-6 (quaternions) of (..., 7, n) arrays.

    θ² comes from u = 1 - |cos θ| by the acos² series to u⁴ (< 1e-10 relative at
    0.1 rad), the weights from the series in
    :class:`_SlerpWeights`. Pairs wider than 0.1 rad are recomputed with the trig formula.
    """
    out = np.empty_like(a)
    t = w.t
    np.subtract(b[..., :3, :], a[..., :3, :], out=out[..., :3, :])
    out[..., :3, :] *= t
    out[..., :3, :] += a[..., :3, :]
    qa, qb = a[..., 3:, :], b[..., 3:, :]
    d = qa[..., 0, :] * qb[..., 0, :]
    for j in (1, 2, 3):
        d += qa[..., j, :] * qb[..., j, :]
    sign = np.copysign(1.0, d)  # shorter arc
    u = 1.0 - np.abs(d)
    x = u * (2.0 + u * (1.0 / 3.0 + u * (8.0 / 45.0 + u * (4.0 / 35.0))))
    w0 = w.s + x * (w.s1 + x * w.s2)
    w1 = t + x * (w.t1 + x * w.t2)
    w1 *= sign
    wide = u > SERIES_MAX_U
    if wide.any():
        s_full, t_full = np.broadcast_to(w.s, u.shape), np.broadcast_to(t, u.shape)
        theta = np.arccos(np.minimum(np.abs(d[wide]), 1.0)) + TINY
        inv = 1.0 / np.sin(theta)
        w0[wide] = np.sin(s_full[wide] * theta) * inv
        w1[wide] = np.sin(t_full[wide] * theta) * inv * sign[wide]
    np.multiply(qa, w0[..., None, :], out=out[..., 3:, :])
    out[..., 3:, :] += qb * w1[..., None, :]
    return out


def _blend_one(a: list[float], b: list[float], t: float) -> list[float]:
    """:func:`_blend` for one 7-vector, in plain Python."""
    d = a[3] * b[3] + a[4] * b[4] + a[5] * b[5] + a[6] * b[6]
    sign = 1.0 if d >= 0 else -1.0
    theta = math.acos(min(abs(d), 1.0)) + TINY
    inv = 1.0 / math.sin(theta)
    w0 = math.sin((1.0 - t) * theta) * inv
    w1 = math.sin(t * theta) * inv * sign
    return [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), a[2] + t * (b[2] - a[2]),
            w0 * a[3] + w1 * b[3], w0 * a[4] + w1 * b[4], w0 * a[5] + w1 * b[5], w0 * a[6] + w1 * b[6]]
