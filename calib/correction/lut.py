"""The paper's look-up table (method ``lut``): a 3D grid of corrections indexed by the
*measured* position, built by Gaussian resampling (:mod:`lut_build`) and read by
trilinear interpolation + slerps (:mod:`lut_apply`)."""
from __future__ import annotations

import math
from dataclasses import asdict

import numpy as np

from arreg.calib.correction.base import CorrectionModel, TrainingData
from arreg.calib.correction.lut_apply import CellTable
from arreg.calib.correction.lut_build import Grid, fill_table, resample
from arreg.calib.correction.registry import register
from arreg.calib.correction.table_options import CORNER_MODES, TableOptions

DEFAULTS = asdict(TableOptions())


@register
class LutModel(CorrectionModel):
    """Correction table on a regular grid.

    Arrays (grid shape ``(nx, ny, nz)``): ``delta_m`` (…, 3) true − measured position,
    ``error_quat_wxyz`` (…, 4) orientation error in the model's error frame, ``valid``
    (computed from samples, not filled), ``count`` and ``weight`` of the samples used.
    """

    method = "lut"

    def __init__(self, metadata: dict, delta_m: np.ndarray, error_quat_wxyz: np.ndarray, valid: np.ndarray,
                 count: np.ndarray, weight: np.ndarray):
        super().__init__(metadata)
        g = metadata["grid"]
        shape = tuple(g["shape"])
        for name, a, tail in (("delta_m", delta_m, (3,)), ("error_quat_wxyz", error_quat_wxyz, (4,)),
                              ("valid", valid, ()), ("count", count, ()), ("weight", weight, ())):
            if a.shape != shape + tail:
                raise ValueError(f"array {name} has shape {a.shape}, the grid needs {shape + tail}")
        if not np.all(np.isfinite(delta_m)) or not np.all(np.isfinite(error_quat_wxyz)):
            raise ValueError("table holds non-finite values")
        self.delta_m, self.error_quat_wxyz = delta_m, error_quat_wxyz
        self.valid, self.count, self.weight = valid.astype(bool), count, weight
        self.corners = metadata.get("params", {}).get("corners", "slerp")
        if self.corners not in CORNER_MODES:
            raise ValueError(f"unknown corner mode {self.corners!r}")
        self.grid = Grid(np.asarray(g["origin_m"], float), float(g["resolution_m"]), shape)
        self.table = CellTable(self.grid.origin_m, self.grid.resolution_m, delta_m, error_quat_wxyz)
        v = self.valid
        cell_ok = np.zeros(shape, bool)
        cell_ok[:-1, :-1, :-1] = (v[:-1, :-1, :-1] & v[1:, :-1, :-1] & v[:-1, 1:, :-1] & v[:-1, :-1, 1:]
                                  & v[1:, 1:, :-1] & v[1:, :-1, 1:] & v[:-1, 1:, 1:] & v[1:, 1:, 1:])
        self._cell_ok = cell_ok.reshape(-1)
        self._local = self.error_frame == "local"

    @classmethod
    def fit(cls, data: TrainingData, metadata: dict, **params) -> "LutModel":
        unknown = set(params) - set(DEFAULTS)
        if unknown:
            raise ValueError(f"unknown lut parameter(s): {', '.join(sorted(unknown))}")
        p = {**DEFAULTS, **params}
        if p["corners"] not in CORNER_MODES:
            raise ValueError(f"corners must be one of {', '.join(CORNER_MODES)}")
        if not (p["sigma"] > 0 and p["cutoff"] > 0):
            raise ValueError("sigma and cutoff must be positive")
        grid = Grid.covering(data.measured_position_m, p["resolution"])
        rs = resample(grid.points(), data.measured_position_m, data.position_delta_m, data.error_quat_wxyz,
                      p["sigma"], p["cutoff"], int(p["min_samples"]), p["min_weight"])
        shape = grid.shape
        valid = rs.valid.reshape(shape)
        delta, quat = fill_table(rs.delta_m.reshape(shape + (3,)), rs.error_quat_wxyz.reshape(shape + (4,)), valid)
        meta = {**metadata, "params": p,
                "grid": {"origin_m": grid.origin_m.tolist(), "resolution_m": grid.resolution_m, "shape": list(shape),
                         "valid_points": int(valid.sum()), "points": int(valid.size)}}
        return cls(meta, delta, quat, valid, rs.count.reshape(shape), rs.weight.reshape(shape))

    def to_arrays(self) -> dict[str, np.ndarray]:
        return {"delta_m": self.delta_m, "error_quat_wxyz": self.error_quat_wxyz, "valid": self.valid,
                "count": self.count, "weight": self.weight}

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray], metadata: dict) -> "LutModel":
        missing = {"delta_m", "error_quat_wxyz", "valid", "count", "weight"} - set(arrays)
        if missing:
            raise ValueError(f"missing array(s) {', '.join(sorted(missing))}")
        return cls(metadata, arrays["delta_m"], arrays["error_quat_wxyz"], arrays["valid"], arrays["count"],
                   arrays["weight"])

    def correction_at(self, position_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self.table.interpolate(position_m, self.corners, self.metadata["params"]["sigma"])

    def inside(self, position_m: np.ndarray) -> np.ndarray:
        """In a cell whose 8 corners were all computed from samples (none filled, not clamped)."""
        p = np.asarray(position_m, dtype=float).reshape(-1, 3)
        f = (p - self.grid.origin_m) / self.grid.resolution_m
        in_box = np.all((f >= 0) & (f <= np.array(self.grid.shape) - 1), axis=1)
        base, _ = self.table.locate(p)
        return in_box & self._cell_ok[base]

    def inside_one(self, position_m) -> bool:
        """:meth:`inside` for one position, in scalar code (same cell, same answer)."""
        t = self.table
        cell = 0
        for k in range(3):
            f = (float(position_m[k]) - t._origin[k]) * t._inv
            if not 0.0 <= f <= t.shape[k] - 1:  # False for NaN too
                return False
            cell += min(int(f), t.shape[k] - 2) * t.strides[k]
        return bool(self._cell_ok[cell])

    def correct(self, position_m, quat_wxyz) -> tuple[np.ndarray, np.ndarray]:
        if self.corners != "slerp":
            return super().correct(position_m, quat_wxyz)
        p = np.asarray(position_m, dtype=float).reshape(-1, 3)
        q = np.asarray(quat_wxyz, dtype=float).reshape(-1, 4)
        if len(p) != len(q):
            raise ValueError(f"{len(p)} positions but {len(q)} quaternions")
        return self.table.correct(p, q, self._local)

    def correct_one(self, position_m, quat_wxyz) -> tuple[np.ndarray, np.ndarray]:
        if self.corners != "slerp":
            return super().correct_one(position_m, quat_wxyz)
        x, y, z = position_m.tolist() if isinstance(position_m, np.ndarray) else map(float, position_m)
        w1, x1, y1, z1 = quat_wxyz.tolist() if isinstance(quat_wxyz, np.ndarray) else map(float, quat_wxyz)
        dx, dy, dz, w2, x2, y2, z2 = self.table.interpolate_one(x, y, z)
        if not self._local:  # error * measured
            w1, x1, y1, z1, w2, x2, y2, z2 = w2, x2, y2, z2, w1, x1, y1, z1
        q = (w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
             w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2)
        n = 1.0 / math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
        return np.array((x + dx, y + dy, z + dz)), np.array((q[0] * n, q[1] * n, q[2] * n, q[3] * n))
