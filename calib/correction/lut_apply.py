"""Interpolating a correction table at measured positions (paper §4.3).

Position corrections are interpolated trilinearly from the 8 corners of the cell the
reading falls in. Orientation errors are interpolated by the paper's sequence of
spherical linear interpolations (Shoemake 1985): four along x, two along y, one along z.
Outside the grid the reading is clamped to the grid's box, so the correction extends
continuously (C0) outward.

Two other corner rules the paper tried (and found to make no significant difference)
are offered: ``svd`` (SVD average of the corners' rotations with trilinear weights) and
``gaussian`` (positions and rotations averaged with Gaussian weights of the distance to
each corner; note this one is *not* C0 across cell faces).

The batch path works on structure-of-arrays chunks that stay in cache; the single-
reading path is plain Python ``math`` on the 8 corners (numpy's per-call overhead would
dominate on one point).
"""
from __future__ import annotations

import math

import numpy as np

from calib import rotations as rot
from calib.averaging import project_to_rotation

CORNER_MODES = ("slerp", "svd", "gaussian")
CHUNK = 1 << 15
_TINY = 1e-30  # keeps sin(t·θ)/sin(θ) finite (= t) when two corners are equal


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

    # --- locating -------------------------------------------------------------------------
    def locate(self, position_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Flat index of each reading's cell corner (0,0,0), (N,), and its fractions t (N, 3)."""
        f = (position_m - self.origin_m) * self._inv
        hi = np.array(self.shape) - 1.0
        f = np.clip(f, 0.0, hi)
        i = np.minimum(np.floor(f), hi - 1.0)
        t = f - i
        i = i.astype(np.intp)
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
        for start in range(0, len(p), CHUNK):
            chunk = p[start:start + CHUNK]
            if mode == "slerp":
                out[start:start + CHUNK] = self._slerp_chunk(chunk)
            else:
                out[start:start + CHUNK] = self._averaged_chunk(chunk, mode, sigma_m or self.resolution_m)
        return out[:, :3], out[:, 3:]

    def _slerp_chunk(self, p: np.ndarray) -> np.ndarray:
        base, t = self.locate(p)
        c = [self.values[base + off].T for off in self._offsets_list]  # 8 × (7, n)
        tx, ty, tz = t[:, 0], t[:, 1], t[:, 2]
        # x: pairs (0,bx=1 offset 4), y: (0, 2), z: (0, 1) in corner order bx*4+by*2+bz
        cx = [_blend(c[k], c[k + 4], tx) for k in (0, 1, 2, 3)]
        cy = [_blend(cx[k], cx[k + 2], ty) for k in (0, 1)]
        return _blend(cy[0], cy[1], tz).T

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
        nx, ny, nz = self.shape
        inv, o = self._inv, self._origin
        idx, frac = [], []
        for v, o_d, n in ((x, o[0], nx), (y, o[1], ny), (z, o[2], nz)):
            f = min(max((v - o_d) * inv, 0.0), n - 1.0)
            i = min(int(f), n - 2)
            idx.append(i)
            frac.append(f - i)
        base = idx[0] * self.strides[0] + idx[1] * self.strides[1] + idx[2]
        c = self.values[[base + off for off in self._offsets_list]].tolist()
        tx, ty, tz = frac
        cx = [_blend_one(c[k], c[k + 4], tx) for k in (0, 1, 2, 3)]
        cy = [_blend_one(cx[k], cx[k + 2], ty) for k in (0, 1)]
        return _blend_one(cy[0], cy[1], tz)


def _blend(a: np.ndarray, b: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Lerp rows 0-2 (positions) and slerp rows 3-6 (quaternions) of (7, n) arrays."""
    out = np.empty_like(a)
    out[:3] = a[:3] + t * (b[:3] - a[:3])
    qa, qb = a[3:], b[3:]
    d = qa[0] * qb[0] + qa[1] * qb[1] + qa[2] * qb[2] + qa[3] * qb[3]
    sign = np.copysign(1.0, d)  # shorter arc
    theta = np.arccos(np.minimum(np.abs(d), 1.0)) + _TINY
    inv = 1.0 / np.sin(theta)
    w0 = np.sin((1.0 - t) * theta) * inv
    w1 = np.sin(t * theta) * inv * sign
    out[3:] = w0 * qa + w1 * qb
    return out


def _blend_one(a: list[float], b: list[float], t: float) -> list[float]:
    """:func:`_blend` for one 7-vector, in plain Python."""
    d = a[3] * b[3] + a[4] * b[4] + a[5] * b[5] + a[6] * b[6]
    sign = 1.0 if d >= 0 else -1.0
    theta = math.acos(min(abs(d), 1.0)) + _TINY
    inv = 1.0 / math.sin(theta)
    w0 = math.sin((1.0 - t) * theta) * inv
    w1 = math.sin(t * theta) * inv * sign
    return [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), a[2] + t * (b[2] - a[2]),
            w0 * a[3] + w1 * b[3], w0 * a[4] + w1 * b[4], w0 * a[5] + w1 * b[5], w0 * a[6] + w1 * b[6]]
