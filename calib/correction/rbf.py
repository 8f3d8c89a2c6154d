"""Baselines: radial basis functions (Zachmann 1997) via scipy's ``RBFInterpolator``.

``rbf-thin-plate`` and ``rbf-multiquadric`` fit the six outputs (position delta, error
rotation vector) over the measured position. A dense RBF on ~11 000 samples needs a
10⁴×10⁴ solve, so the centres are one averaged sample per ``center_spacing`` voxel
(a few thousand), and ``smoothing`` absorbs reading noise. Both keep C0 continuity
(global, not neighbour-limited, interpolants; queries clamped to the data's box).
"""
from __future__ import annotations

import numpy as np
from scipy.interpolate import RBFInterpolator

from arreg.calib.correction.base import CorrectionModel, TrainingData
from arreg.calib.correction.fitting import SupportRegion, split_outputs, targets
from arreg.calib.correction.registry import register


def voxel_centres(p: np.ndarray, y: np.ndarray, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Mean position and mean target of the samples in each occupied voxel."""
    keys = np.floor(p / spacing).astype(np.int64)
    _, inverse, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    pc = np.stack([np.bincount(inverse, p[:, c]) for c in range(3)], axis=1) / counts[:, None]
    yc = np.stack([np.bincount(inverse, y[:, c]) for c in range(y.shape[1])], axis=1) / counts[:, None]
    return pc, yc


class _RbfModel(CorrectionModel):
    kernel = ""

    def __init__(self, metadata: dict, centres_m: np.ndarray, values: np.ndarray, support_m: np.ndarray):
        super().__init__(metadata)
        if centres_m.ndim != 2 or centres_m.shape[1] != 3 or values.shape != (len(centres_m), 6):
            raise ValueError(f"centres {centres_m.shape} and values {values.shape} do not match")
        prm = metadata["params"]
        self.centres_m, self.values = centres_m, values
        self.rbf = RBFInterpolator(centres_m, values, kernel=self.kernel, epsilon=prm["epsilon"],
                                   smoothing=prm["smoothing"], degree=1)
        self.support = SupportRegion(support_m, prm["inside_radius"])

    @classmethod
    def fit(cls, data: TrainingData, metadata: dict, center_spacing: float = 0.1, smoothing: float = 1e-3,
            epsilon: float = 5.0, inside_radius: float = 0.15) -> "_RbfModel":
        centres, values = voxel_centres(data.measured_position_m, targets(data), center_spacing)
        meta = {**metadata, "params": {"center_spacing": center_spacing, "smoothing": smoothing, "epsilon": epsilon,
                                       "inside_radius": inside_radius, "centres": int(len(centres))}}
        return cls(meta, centres, values, data.measured_position_m)

    def correction_at(self, position_m):
        return split_outputs(self.rbf(self.support.clamp(np.asarray(position_m, float).reshape(-1, 3))))

    def inside(self, position_m):
        return self.support.inside(position_m)

    def to_arrays(self):
        return {"centres_m": self.centres_m, "values": self.values, "support_m": self.support.positions_m}

    @classmethod
    def from_arrays(cls, arrays, metadata):
        return cls(metadata, arrays["centres_m"], arrays["values"], arrays["support_m"])


@register
class ThinPlateModel(_RbfModel):
    method = "rbf-thin-plate"
    kernel = "thin_plate_spline"


@register
class MultiquadricModel(_RbfModel):
    method = "rbf-multiquadric"
    kernel = "multiquadric"
