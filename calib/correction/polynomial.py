"""Baseline: polynomial least squares in the measured position (Bryson 1992; Kindratenko 2000).

Each of the six outputs (position delta, error rotation vector) is a polynomial of total
degree ``degree`` in the normalised measured position. With ``degree=None`` the degree is
chosen by held-out error: fit on 80 % of the samples, pick the degree with the smallest
validation position error, refit on all samples.
"""
from __future__ import annotations

import itertools

import numpy as np

from arreg.calib.correction.base import CorrectionModel, TrainingData
from arreg.calib.correction.fitting import SupportRegion, holdout_split, split_outputs, targets
from arreg.calib.correction.registry import register

MAX_DEGREE = 6


def exponents(degree: int) -> np.ndarray:
    """(M, 3) exponents of every monomial x^a y^b z^c with a+b+c <= degree."""
    return np.array([e for e in itertools.product(range(degree + 1), repeat=3) if sum(e) <= degree])


def design(p_norm: np.ndarray, exps: np.ndarray) -> np.ndarray:
    return np.prod(p_norm[:, None, :] ** exps[None], axis=2)


def _fit(p_norm: np.ndarray, y: np.ndarray, degree: int) -> np.ndarray:
    exps = exponents(degree)
    coef, *_ = np.linalg.lstsq(design(p_norm, exps), y, rcond=None)
    return coef


@register
class PolynomialModel(CorrectionModel):
    method = "polynomial"

    def __init__(self, metadata: dict, coef: np.ndarray, centre: np.ndarray, scale: np.ndarray,
                 support_m: np.ndarray):
        super().__init__(metadata)
        self.degree = int(metadata["params"]["degree"])
        self.exps = exponents(self.degree)
        if coef.shape != (len(self.exps), 6):
            raise ValueError(f"coefficients have shape {coef.shape}, degree {self.degree} needs {(len(self.exps), 6)}")
        self.coef, self.centre, self.scale = coef, centre, scale
        self.support = SupportRegion(support_m, metadata["params"]["inside_radius"])

    @classmethod
    def fit(cls, data: TrainingData, metadata: dict, degree: int | None = None, inside_radius: float = 0.15,
            seed: int = 0) -> "PolynomialModel":
        p = data.measured_position_m
        centre = 0.5 * (p.min(axis=0) + p.max(axis=0))
        scale = np.maximum(0.5 * (p.max(axis=0) - p.min(axis=0)), 1e-6)
        pn, y = (p - centre) / scale, targets(data)
        scores = {}
        if degree is None:
            train, val = holdout_split(len(p), seed=seed)
            for d in range(1, MAX_DEGREE + 1):
                if len(exponents(d)) >= len(train):
                    break
                coef = _fit(pn[train], y[train], d)
                resid = design(pn[val], exponents(d)) @ coef - y[val]
                scores[d] = float(np.mean(np.linalg.norm(resid[:, :3], axis=1)))
            degree = min(scores, key=scores.get)
        coef = _fit(pn, y, int(degree))
        meta = {**metadata, "params": {"degree": int(degree), "inside_radius": inside_radius, "seed": seed},
                "holdout_position_error_m_by_degree": {str(k): v for k, v in scores.items()}}
        return cls(meta, coef, centre, scale, p)

    def correction_at(self, position_m):
        pn = (self.support.clamp(np.asarray(position_m, float).reshape(-1, 3)) - self.centre) / self.scale
        return split_outputs(design(pn, self.exps) @ self.coef)

    def inside(self, position_m):
        return self.support.inside(position_m)

    def to_arrays(self):
        return {"coef": self.coef, "centre": self.centre, "scale": self.scale, "support_m": self.support.positions_m}

    @classmethod
    def from_arrays(cls, arrays, metadata):
        return cls(metadata, arrays["coef"], arrays["centre"], arrays["scale"], arrays["support_m"])
