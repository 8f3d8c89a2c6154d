"""A calibrated 95 % bound on a corrected reading's remaining error, stored with its model.

The bound at a measured pose ``(p, R)`` is ``quantile * scale(p, R)`` for position (m) and
orientation (rad), where

.. math::

    \\log s(p, R) = g(\\mathrm{clamp}(p)) + c \\cdot f(R) + b \\log(1 + d_{out}(p) / d_{ref})

* ``g`` is a table of log-scales on a regular grid (trilinear), computed at build time from
  where the training data say the error is large: distance to the k-th nearest training
  sample, the local sample noise, distance from the transmitter (:mod:`bound_fit`);
* ``f(R)`` are orientation features (the rotation matrix's entries and their squares), so a
  receiver orientation the model corrects badly gets a wider bound;
* ``d_out`` is how far ``p`` lies outside the grid's box: the bound keeps widening, finitely,
  the way the nearest-sample distance term would.

The quantiles are split-conformal: the 95 % quantile of ``|residual| / scale`` over residuals
the model did not see (spatially blocked cross-validation inside the training data), those
residuals kept in the file as :attr:`ErrorBound.calibration` for a later drift check. How it
is fitted, and why the blocks are the size they are, is :mod:`arreg.calib.correction.bound_fit`;
the coverage measured on independent test sets is in ``benchmarks/RESULTS.md`` ("Error bound").
"""
from __future__ import annotations

import math

import numpy as np

from arreg.calib import rotations as rot

PREFIX = "bound_"
CALIBRATION_KEYS = ("position_m", "quat_wxyz", "pos_residual_m", "ori_residual_rotvec")
N_ORIENTATION_FEATURES = 18  # 9 rotation-matrix entries and their 9 squares (minus 1/3, their SO(3) mean)


def orientation_features(quat_wxyz: np.ndarray) -> np.ndarray:
    """(N, 4) -> (N, 18): receiver2transmitter matrix entries ``R_ij`` and ``R_ij² - 1/3``."""
    m = rot.matrix_from_quat(np.asarray(quat_wxyz, float).reshape(-1, 4)).reshape(-1, 9)
    return np.concatenate([m, m * m - 1.0 / 3.0], axis=1)


def _matrix_one(w: float, x: float, y: float, z: float) -> tuple[float, ...]:
    """Row-major rotation matrix of one (normalised here) quaternion, pure Python."""
    n = 1.0 / math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w * n, x * n, y * n, z * n
    return (1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
            2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
            2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y))


class ErrorBound:
    """Per-reading 95 % bounds on the corrected position (m) and orientation (rad) error.

    ``log_pos_grid``/``log_ori_grid`` (nx, ny, nz): log-scales on the grid of ``origin_m``
    (3,) and ``resolution_m``; ``pos_coef``/``ori_coef`` (18,) orientation-feature weights;
    ``metadata`` holds ``pos_quantile``, ``ori_quantile``, the outside-the-grid slopes
    (``pos_outside_slope``, ``ori_outside_slope``, ``outside_ref_m``) and how it was
    calibrated (method, folds, block size, coverage in cross-validation).
    """

    def __init__(self, metadata: dict, log_pos_grid: np.ndarray, log_ori_grid: np.ndarray, pos_coef: np.ndarray,
                 ori_coef: np.ndarray, calibration: dict[str, np.ndarray]):
        self.metadata = metadata
        g = metadata["grid"]
        self.origin_m = np.asarray(g["origin_m"], float).reshape(3)
        self.resolution_m = float(g["resolution_m"])
        self.shape = tuple(int(v) for v in g["shape"])
        for name, a in (("log_pos_grid", log_pos_grid), ("log_ori_grid", log_ori_grid)):
            if a.shape != self.shape:
                raise ValueError(f"array {PREFIX}{name} has shape {a.shape}, the bound's grid needs {self.shape}")
            if min(self.shape) < 2:
                raise ValueError(f"array {PREFIX}{name}: the bound's grid needs >= 2 points per axis")
        for name, a in (("pos_coef", pos_coef), ("ori_coef", ori_coef)):
            if a.shape != (N_ORIENTATION_FEATURES,):
                raise ValueError(f"array {PREFIX}{name} has shape {a.shape}, expected ({N_ORIENTATION_FEATURES},)")
        missing = set(CALIBRATION_KEYS) - set(calibration)
        if missing:
            raise ValueError(f"missing array(s) {', '.join(PREFIX + 'cal_' + k for k in sorted(missing))}")
        self.log_pos_grid = np.asarray(log_pos_grid, float)
        self.log_ori_grid = np.asarray(log_ori_grid, float)
        self.pos_coef, self.ori_coef = np.asarray(pos_coef, float), np.asarray(ori_coef, float)
        self.calibration = {k: np.asarray(calibration[k], float) for k in CALIBRATION_KEYS}
        self.pos_quantile = float(metadata["pos_quantile"])
        self.ori_quantile = float(metadata["ori_quantile"])
        self._slopes = (float(metadata["pos_outside_slope"]), float(metadata["ori_outside_slope"]))
        self._ref = float(metadata["outside_ref_m"])
        self._hi = self.origin_m + self.resolution_m * (np.array(self.shape) - 1)
        # scalar path: plain Python lists and numbers, no numpy scalars per reading
        self._pos_list, self._ori_list = self.log_pos_grid.ravel().tolist(), self.log_ori_grid.ravel().tolist()
        self._pc, self._oc = self.pos_coef.tolist(), self.ori_coef.tolist()
        self._o, self._lo_l, self._hi_l = self.origin_m.tolist(), self.origin_m.tolist(), self._hi.tolist()
        self._strides = (self.shape[1] * self.shape[2], self.shape[2], 1)

    # --- batch ----------------------------------------------------------------------------
    def _grid_terms(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Trilinear log-scales at the clamped positions and log(1 + outside/ref), (N,) each."""
        c = np.clip(p, self.origin_m, self._hi)
        outside = np.linalg.norm(p - c, axis=1)
        f = (c - self.origin_m) / self.resolution_m
        base = np.minimum(np.floor(f).astype(np.int64), np.array(self.shape) - 2)
        t = f - base
        lp, lo = np.zeros(len(p)), np.zeros(len(p))
        for dx in (0, 1):
            for dy in (0, 1):
                for dz in (0, 1):
                    w = ((t[:, 0] if dx else 1 - t[:, 0]) * (t[:, 1] if dy else 1 - t[:, 1])
                         * (t[:, 2] if dz else 1 - t[:, 2]))
                    i, j, k = base[:, 0] + dx, base[:, 1] + dy, base[:, 2] + dz
                    lp += w * self.log_pos_grid[i, j, k]
                    lo += w * self.log_ori_grid[i, j, k]
        return lp, lo, np.log1p(outside / self._ref)

    def scale(self, position_m, quat_wxyz) -> tuple[np.ndarray, np.ndarray]:
        """Per-reading scales (N,) m and (N,) rad at measured poses (N, 3), (N, 4); NaN for a
        reading with a non-finite value."""
        p = np.asarray(position_m, float).reshape(-1, 3)
        q = np.asarray(quat_wxyz, float).reshape(-1, 4)
        if len(p) != len(q):
            raise ValueError(f"{len(p)} positions but {len(q)} quaternions")
        ok = np.all(np.isfinite(p), axis=1) & np.all(np.isfinite(q), axis=1) & (np.linalg.norm(q, axis=1) > 0)
        pos, ori = np.full(len(p), np.nan), np.full(len(p), np.nan)
        if ok.any():
            lp, lo, out = self._grid_terms(p[ok])
            feats = orientation_features(q[ok])
            pos[ok] = np.exp(lp + feats @ self.pos_coef + self._slopes[0] * out)
            ori[ok] = np.exp(lo + feats @ self.ori_coef + self._slopes[1] * out)
        return pos, ori

    def predict(self, position_m, quat_wxyz) -> tuple[np.ndarray, np.ndarray]:
        """95 % bounds (N,) m and (N,) rad on the corrected reading's error at measured poses."""
        pos, ori = self.scale(position_m, quat_wxyz)
        return self.pos_quantile * pos, self.ori_quantile * ori

    # --- one reading ----------------------------------------------------------------------
    def predict_one(self, position_m, quat_wxyz) -> tuple[float, float]:
        """:meth:`predict` for one reading (3,), (4,), in pure Python (a few µs per call)."""
        x, y, z = (float(v) for v in position_m)
        w, qx, qy, qz = (float(v) for v in quat_wxyz)
        if not all(map(math.isfinite, (x, y, z, w, qx, qy, qz))) or w * w + qx * qx + qy * qy + qz * qz == 0:
            return math.nan, math.nan
        lo_l, hi_l, res = self._lo_l, self._hi_l, self.resolution_m
        out2, cell, ts = 0.0, 0, []
        for axis, v in enumerate((x, y, z)):
            c = min(max(v, lo_l[axis]), hi_l[axis])
            out2 += (v - c) ** 2
            f = (c - lo_l[axis]) / res
            b = min(int(f), self.shape[axis] - 2)
            ts.append(f - b)
            cell += b * self._strides[axis]
        tx, ty, tz = ts
        sx, sy, sz = self._strides
        lp = lo = 0.0
        gp, go = self._pos_list, self._ori_list
        for dx, wx in ((0, 1 - tx), (sx, tx)):
            for dy, wy in ((0, 1 - ty), (sy, ty)):
                for dz, wz in ((0, 1 - tz), (sz, tz)):
                    wgt = wx * wy * wz
                    i = cell + dx + dy + dz
                    lp += wgt * gp[i]
                    lo += wgt * go[i]
        m = _matrix_one(w, qx, qy, qz)
        pc, oc = self._pc, self._oc
        for k in range(9):
            v, v2 = m[k], m[k] * m[k] - 1.0 / 3.0
            lp += pc[k] * v + pc[k + 9] * v2
            lo += oc[k] * v + oc[k + 9] * v2
        out = math.log1p(math.sqrt(out2) / self._ref)
        return (self.pos_quantile * math.exp(lp + self._slopes[0] * out),
                self.ori_quantile * math.exp(lo + self._slopes[1] * out))

    # --- storage --------------------------------------------------------------------------
    def to_arrays(self) -> dict[str, np.ndarray]:
        """The arrays of a model file, every name prefixed ``bound_``."""
        arrays = {"log_pos_grid": self.log_pos_grid, "log_ori_grid": self.log_ori_grid,
                  "pos_coef": self.pos_coef, "ori_coef": self.ori_coef,
                  **{f"cal_{k}": v for k, v in self.calibration.items()}}
        return {PREFIX + k: v for k, v in arrays.items()}

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray], metadata: dict) -> "ErrorBound":
        """Rebuild from :meth:`to_arrays` (names with or without the prefix ``bound_``)."""
        a = {k[len(PREFIX):] if k.startswith(PREFIX) else k: v for k, v in arrays.items()}
        need = {"log_pos_grid", "log_ori_grid", "pos_coef", "ori_coef"} | {f"cal_{k}" for k in CALIBRATION_KEYS}
        missing = need - set(a)
        if missing:
            raise ValueError(f"missing array(s) {', '.join(PREFIX + k for k in sorted(missing))}")
        for key in ("grid", "pos_quantile", "ori_quantile", "pos_outside_slope", "ori_outside_slope", "outside_ref_m"):
            if key not in metadata:
                raise ValueError(f"bound metadata has no {key!r}")
        return cls(metadata, a["log_pos_grid"], a["log_ori_grid"], a["pos_coef"], a["ori_coef"],
                   {k: a[f"cal_{k}"] for k in CALIBRATION_KEYS})
