"""Method ``orientation-poly``: the 3D table plus one global polynomial in (position, orientation).

The residual the 3D table leaves is modelled as ``Σ_{j,k} a_jk P_j(u) f_k(R)``: the
orientation features ``f_k`` (:mod:`arreg.calib.orientation_features`) times the monomials
``P_j`` of total degree ≤ ``degree`` in ``u``, the measured position scaled to [-1, 1]
over the training box (Ikits et al. 2001 fit polynomials in position and orientation; here
the orientation part is the exact function space a coil imperfection spans). The
coefficients come from one ridge least-squares fit over all samples. Outside the box
``u`` is clamped, so the polynomial cannot run away and the correction stays C0.
"""
from __future__ import annotations

import itertools

import numpy as np

from arreg.calib.correction.orientation_residual import N_OUT, OrientationResidualModel, ridge_solve
from arreg.calib.correction.registry import register
from arreg.calib.orientation_features import DESIGN_FROM_MONOMIALS, N_FEATURES

DEFAULTS = {"degree": None, "ridge": 1.0}  # degree None: chosen by held-out error
MAX_AUTO_DEGREE = 3
_HOLDOUT_EVERY = 5  # every 5th sample validates the degree choice
_CHUNK = 16384


def monomial_exponents(degree: int) -> np.ndarray:
    """(J, 3) exponents of the monomials in 3 variables of total degree ≤ ``degree``, lowest
    degree first (so a lower degree's design is a leading block of a higher one's)."""
    if not (isinstance(degree, (int, np.integer)) and 0 <= degree <= 6):
        raise ValueError(f"degree must be an integer in 0..6, got {degree!r}")
    exps = [e for e in itertools.product(range(degree + 1), repeat=3) if sum(e) <= degree]
    return np.array(sorted(exps, key=sum))


def poly_orientation_design(u: np.ndarray, design: np.ndarray, exponents: np.ndarray) -> np.ndarray:
    """(N, J·35) products of monomials of ``u`` (N, 3) and orientation designs (N, 35)."""
    mono = np.prod(u[:, None, :] ** exponents[None], axis=2)
    return (mono[:, :, None] * design[:, None, :]).reshape(len(u), -1)


def choose_degree(u: np.ndarray, design: np.ndarray, residual: np.ndarray, ridge: float) -> tuple[int, dict]:
    """The degree 0..MAX_AUTO_DEGREE whose fit on 4/5 of the samples best predicts the other 1/5.

    Scores are mean squared held-out errors with each output scaled by its spread (metres and
    radians are not comparable). One Gram matrix serves every degree (leading blocks).
    """
    val = np.arange(len(u)) % _HOLDOUT_EVERY == 0
    if val.sum() < 1 or (~val).sum() < 1:
        return 0, {"held_out_score": {}}
    x = poly_orientation_design(u, design, monomial_exponents(MAX_AUTO_DEGREE))
    scale = residual.std(axis=0) + 1e-12
    gram, rhs = x[~val].T @ x[~val], x[~val].T @ residual[~val]
    scores = {}
    for d in range(MAX_AUTO_DEGREE + 1):
        k = len(monomial_exponents(d)) * N_FEATURES
        coef = ridge_solve(gram[:k, :k], rhs[:k], ridge)
        scores[d] = float(np.mean(((x[val, :k] @ coef - residual[val]) / scale) ** 2))
    best = min(scores, key=scores.get)
    return best, {"held_out_score": {str(d): v for d, v in scores.items()}}


@register
class OrientationPolyModel(OrientationResidualModel):
    """Arrays: the base ``lut``'s (prefixed ``base_``) and ``coef`` (J·35, 6)."""

    method = "orientation-poly"
    residual_arrays = ("coef",)

    @classmethod
    def defaults(cls) -> dict:
        return dict(DEFAULTS)

    @classmethod
    def fit_residual(cls, position_m, design, residual, params):
        if not params["ridge"] > 0:
            raise ValueError("ridge must be positive")
        lo, hi = position_m.min(axis=0), position_m.max(axis=0)
        centre, half = (lo + hi) / 2, np.maximum((hi - lo) / 2, 1e-6)
        u = np.clip((position_m - centre) / half, -1, 1)
        extra = {"box": {"centre_m": centre.tolist(), "half_size_m": half.tolist()}}
        if params["degree"] is None:
            params["degree"], extra["degree_selection"] = choose_degree(u, design, residual, params["ridge"])
        x = poly_orientation_design(u, design, monomial_exponents(params["degree"]))
        return {"coef": ridge_solve(x.T @ x, x.T @ residual, params["ridge"])}, extra

    def setup(self) -> None:
        box = self.metadata.get("box")
        if not box:
            raise ValueError("metadata has no 'box'")
        self._centre = np.asarray(box["centre_m"], float)
        self._half = np.asarray(box["half_size_m"], float)
        self._exps = monomial_exponents(self.metadata["params"]["degree"])
        coef = self.arrays["coef"]
        want = (len(self._exps) * N_FEATURES, N_OUT)
        if coef.shape != want or not np.all(np.isfinite(coef)):
            raise ValueError(f"array coef has shape {coef.shape} (want {want}) or non-finite values")
        self._coef = coef
        self._centre_list, self._half_list = self._centre.tolist(), self._half.tolist()
        self._exps_list = self._exps.tolist()
        self._powers = range(int(self._exps.max(initial=0)) + 1)
        # single-reading form: (100, J·6), linear in the orientation monomials
        per_j = coef.reshape(len(self._exps), N_FEATURES, N_OUT)
        self._coef_by_feature = np.ascontiguousarray(per_j.transpose(1, 0, 2).reshape(N_FEATURES, -1))
        self._coef_mono = np.einsum("fm,jfo->mjo", DESIGN_FROM_MONOMIALS, per_j).reshape(100, -1)

    def residual(self, position_m: np.ndarray, design: np.ndarray) -> np.ndarray:
        out = np.empty((len(position_m), N_OUT))
        for start in range(0, len(position_m), _CHUNK):
            sl = slice(start, start + _CHUNK)
            u = np.clip((position_m[sl] - self._centre) / self._half, -1, 1)
            mono = np.prod(u[:, None, :] ** self._exps[None], axis=2)
            # Σ_j mono_j · (design @ C_j): never builds the (n, J·35) design
            per_j = (design[sl] @ self._coef_by_feature).reshape(len(u), len(self._exps), N_OUT)
            out[sl] = np.einsum("nj,njo->no", mono, per_j)
        return out

    def residual_one(self, x: float, y: float, z: float, monomials: np.ndarray) -> np.ndarray:
        (cx, cy, cz), (hx, hy, hz) = self._centre_list, self._half_list
        px, py, pz = ([u ** k for k in self._powers] for u in (min(max((x - cx) / hx, -1.0), 1.0),
                                                               min(max((y - cy) / hy, -1.0), 1.0),
                                                               min(max((z - cz) / hz, -1.0), 1.0)))
        mono = np.array([px[a] * py[b] * pz[c] for a, b, c in self._exps_list])
        return mono @ (monomials @ self._coef_mono).reshape(len(mono), N_OUT)
