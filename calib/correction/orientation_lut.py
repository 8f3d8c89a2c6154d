"""Method ``orientation-lut``: the 3D table plus a coarse table of linear orientation models.

Each point of a coarse grid (default 15 cm) holds a 35×6 matrix ``C_g``: the residual
the 3D table leaves is ``x(R) · C`` with ``x`` the orientation features
(:mod:`arreg.calib.orientation_features`). ``C_g`` is fitted by Gaussian-weighted ridge least
squares over the samples near ``g`` (by measured position); the ridge term shrinks it to
zero — i.e. to the plain 3D correction — where samples are few, and grid points with no
sample at all hold zero. At run time ``C`` is interpolated trilinearly between the 8
corners of the reading's cell (clamped to the grid outside it), so the correction is C0.
"""
from __future__ import annotations

import math

import numpy as np
from scipy import sparse
from scipy.spatial import cKDTree

from arreg.calib.correction.lut_build import Grid
from arreg.calib.correction.orientation_residual import (N_OUT, OrientationResidualModel, check_coefficients,
                                                   ridge_solve)
from arreg.calib.correction.registry import register
from arreg.calib.orientation_features import DESIGN_FROM_MONOMIALS, N_FEATURES

DEFAULTS = {"orientation_resolution": 0.15, "orientation_sigma": 0.15, "orientation_cutoff": 0.45,
            "ridge": 1.0}
_CHUNK = 4096
_CORNERS = np.array([[bx, by, bz] for bx in (0, 1) for by in (0, 1) for bz in (0, 1)])


def corner_weights(position_m: np.ndarray, grid: Grid) -> tuple[np.ndarray, np.ndarray]:
    """Flat indices (N, 8) and trilinear weights (N, 8) of each position's cell corners.

    Positions outside the grid are clamped to its box, so the weights are continuous. A NaN
    position gives NaN weights (and so a NaN correction), never a table read of a made-up cell.
    """
    hi = np.array(grid.shape) - 1.0
    f = np.clip((position_m - grid.origin_m) / grid.resolution_m, 0.0, hi)
    base = np.minimum(np.floor(f), hi - 1.0)
    t = f - base
    idx = np.ravel_multi_index((np.nan_to_num(base, nan=0.0).astype(np.intp)[:, None, :] + _CORNERS).transpose(2, 0, 1), grid.shape)
    w = np.prod(np.where(_CORNERS == 1, t[:, None, :], 1.0 - t[:, None, :]), axis=2)
    return idx, w


@register
class OrientationLutModel(OrientationResidualModel):
    """Arrays: the base ``lut``'s (prefixed ``base_``), ``coef`` (nx, ny, nz, 35, 6) and
    ``weight`` (nx, ny, nz) total Gaussian weight of the samples behind each grid point."""

    method = "orientation-lut"
    residual_arrays = ("coef", "weight")

    @classmethod
    def defaults(cls) -> dict:
        return dict(DEFAULTS)

    @classmethod
    def fit_residual(cls, position_m, design, residual, params):
        if not (params["orientation_sigma"] > 0 and params["orientation_cutoff"] > 0 and params["ridge"] > 0):
            raise ValueError("orientation_sigma, orientation_cutoff and ridge must be positive")
        grid = Grid.covering(position_m, params["orientation_resolution"])
        pairs = cKDTree(grid.points()).sparse_distance_matrix(
            cKDTree(position_m), params["orientation_cutoff"], output_type="ndarray")
        n_grid = int(np.prod(grid.shape))
        w = np.exp(-0.5 * (pairs["v"] / params["orientation_sigma"]) ** 2)
        weights = sparse.csr_array((w, (pairs["i"], pairs["j"])), shape=(n_grid, len(position_m)))
        # Every grid point's weighted normal equations at once: (G×S sparse) @ (S × products).
        # Sparse-dense products run in scipy's own loop, not in (multi-threaded) BLAS: a loop of
        # small matmuls waits on BLAS's threads, which a loaded machine makes very slow.
        iu = np.triu_indices(N_FEATURES)
        upper = weights @ (design[:, iu[0]] * design[:, iu[1]])
        gram = np.zeros((n_grid, N_FEATURES, N_FEATURES))
        gram[:, iu[0], iu[1]] = upper
        gram[:, iu[1], iu[0]] = upper
        rhs = (weights @ (design[:, :, None] * residual[:, None, :]).reshape(len(design), -1)).reshape(
            n_grid, N_FEATURES, N_OUT)
        coef = ridge_solve(gram, rhs, params["ridge"])
        weight = np.bincount(pairs["i"], w, minlength=n_grid)
        shape = grid.shape
        extra = {"orientation_grid": {"origin_m": grid.origin_m.tolist(), "resolution_m": grid.resolution_m,
                                      "shape": list(shape)}}
        return {"coef": coef.reshape(shape + (N_FEATURES, N_OUT)), "weight": weight.reshape(shape)}, extra

    def setup(self) -> None:
        g = self.metadata.get("orientation_grid")
        if not g:
            raise ValueError("metadata has no 'orientation_grid'")
        self.grid = Grid(np.asarray(g["origin_m"], float), float(g["resolution_m"]), tuple(g["shape"]))
        check_coefficients("coef", self.arrays["coef"], self.grid.shape)
        self._coef = self.arrays["coef"].reshape(-1, N_FEATURES, N_OUT)
        # single-reading form: linear in the 100 monomials, one (600,) row per grid point
        self._coef_rows = np.einsum("fm,gfo->gmo", DESIGN_FROM_MONOMIALS, self._coef).reshape(len(self._coef), -1)
        nx, ny, nz = self.grid.shape
        self._offsets = np.array([bx * ny * nz + by * nz + bz for bx in (0, 1) for by in (0, 1) for bz in (0, 1)])
        self._origin, self._inv = self.grid.origin_m.tolist(), 1.0 / self.grid.resolution_m

    def residual(self, position_m: np.ndarray, design: np.ndarray) -> np.ndarray:
        out = np.empty((len(position_m), N_OUT))
        for start in range(0, len(position_m), _CHUNK):
            sl = slice(start, start + _CHUNK)
            idx, w = corner_weights(position_m[sl], self.grid)
            c = np.einsum("nk,nkfo->nfo", w, self._coef[idx])
            out[sl] = np.einsum("nf,nfo->no", design[sl], c)
        return out

    def residual_one(self, x: float, y: float, z: float, monomials: np.ndarray) -> np.ndarray:
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
            return np.full(N_OUT, np.nan)  # like the batch path: NaN in, NaN out
        (ox, oy, oz), inv, (nx, ny, nz) = self._origin, self._inv, self.grid.shape
        fx = min(max((x - ox) * inv, 0.0), nx - 1.0)
        fy = min(max((y - oy) * inv, 0.0), ny - 1.0)
        fz = min(max((z - oz) * inv, 0.0), nz - 1.0)
        ix, iy, iz = min(int(fx), nx - 2), min(int(fy), ny - 2), min(int(fz), nz - 2)
        tx, ty, tz = fx - ix, fy - iy, fz - iz
        base = (ix * ny + iy) * nz + iz
        ux, uy, uz = 1 - tx, 1 - ty, 1 - tz
        w = np.array((ux * uy * uz, ux * uy * tz, ux * ty * uz, ux * ty * tz,
                      tx * uy * uz, tx * uy * tz, tx * ty * uz, tx * ty * tz))
        c = (w @ self._coef_rows[self._offsets + base]).reshape(100, N_OUT)
        return monomials @ c
