"""Orientation-aware correction as the paper's 3D table plus a model of what it leaves.

The paper's table (method ``lut``) corrects the part of the error that depends on the
measured position only. What it leaves at a sample is, for a receiver with imperfect
coils, a function of the measured orientation (paper §4.7) that varies slowly with
position. An :class:`OrientationResidualModel` therefore has two stages:

1. the ``lut`` model, fitted to the samples as usual;
2. a residual model ``r(p, R) = Σ_k c_k(p) f_k(R)`` over the orientation features of
   :mod:`arreg.calib.orientation_features` (evaluated at the LUT-corrected orientation),
   fitted by ridge least squares to the residuals ``[true − corrected position (m),
   rotation vector of the remaining orientation error (rad)]``;
3. ``backfit`` more rounds: the table refitted to the samples with the residual model's
   part removed, then the residual model refitted to what the new table leaves.

Correction applies the table, then the residual: ``p + d(p) + r_p``, and
``exp(r_θ) · E(p) · q`` (world error frame; ``exp(r_θ) · q · E(p)`` for local). The residual
rotation is always on the world side, whatever the table's error frame: a coil
imperfection's world-side error is quadratic in ``R`` (in the feature span), its
receiver-side error ``Rᵀ r_θ`` is not.

The ridge penalty pulls the residual model to zero where the data are thin, so the
correction falls back to the 3D table there; every stage is continuous in ``p`` and
``R``, so the whole correction is C0. Subclasses say how ``c_k(p)`` depends on position
(a coarse table, :mod:`orientation_lut`; a global polynomial, :mod:`orientation_global`).
"""
from __future__ import annotations

import math

import numpy as np

from arreg.calib import rotations as rot
from arreg.calib.correction.base import CorrectionModel, TrainingData
from arreg.calib.correction.orientation_error import apply_orientation_error, orientation_error
from arreg.calib.correction.lut import LutModel
from arreg.calib.orientation_features import (DESIGN_FROM_MONOMIALS, N_FEATURES, orientation_design,
                                        quadratic_monomials_one)

N_OUT = 6  # residual position (3, m) and rotation vector (3, rad)
COMMON_DEFAULTS = {"backfit": 3}  # table/residual alternations after the first fit
_BASE_PREFIX = "base_"


def split_params(params: dict, own_defaults: dict) -> tuple[dict, dict]:
    """Split ``params`` into (own, base-LUT) parameters; base ones are spelled ``lut_<name>``."""
    own = {k: v for k, v in params.items() if not k.startswith("lut_")}
    unknown = set(own) - set(own_defaults)
    if unknown:
        raise ValueError(f"unknown parameter(s): {', '.join(sorted(unknown))} "
                         f"(known: {', '.join(sorted(own_defaults))}, and lut_<param> for the 3D table)")
    base = {k[4:]: v for k, v in params.items() if k.startswith("lut_")}
    return {**own_defaults, **own}, base


def _without_residual(data: TrainingData, true_quat_wxyz: np.ndarray, residual: np.ndarray) -> TrainingData:
    """``data`` with the residual model's (S, 6) corrections taken out of the targets, so the 3D
    table is fitted to the orientation-independent part only: its rotation target is what
    turns the measured rotation into ``exp(-r_θ) · true`` (on the table's own error side)."""
    target_q = rot.quat_multiply(rot.quat_from_rotvec(-residual[:, 3:]), true_quat_wxyz)
    return TrainingData(data.measured_position_m, data.measured_quat_wxyz, data.position_delta_m - residual[:, :3],
                        orientation_error(data.measured_quat_wxyz, target_q, data.error_frame), data.error_frame)


def ridge_solve(gram: np.ndarray, rhs: np.ndarray, ridge: float) -> np.ndarray:
    """Solve ``(G + ridge·I) C = B`` for batched (..., F, F) grams and (..., F, O) right sides."""
    f = gram.shape[-1]
    return np.linalg.solve(gram + ridge * np.eye(f), rhs)


class OrientationResidualModel(CorrectionModel):
    """A ``lut`` base plus a residual model in orientation features (abstract: no method name).

    Subclasses implement :meth:`defaults`, :meth:`fit_residual` (the residual model's arrays
    and extra metadata), :meth:`setup` (check and precompute), :meth:`residual` (batch) and,
    for speed, :meth:`residual_one`; they list their array names in ``residual_arrays``.
    """

    residual_arrays: tuple[str, ...] = ()

    def __init__(self, metadata: dict, base: LutModel, arrays: dict[str, np.ndarray]):
        super().__init__(metadata)
        if base.error_frame != self.error_frame:
            raise ValueError(f"base table error frame {base.error_frame!r} differs from {self.error_frame!r}")
        missing = set(self.residual_arrays) - set(arrays)
        if missing:
            raise ValueError(f"missing array(s) {', '.join(sorted(missing))}")
        self.base = base
        self.arrays = {k: np.asarray(arrays[k]) for k in self.residual_arrays}
        self._local = self.error_frame == "local"
        self.setup()

    # --- what a subclass implements -------------------------------------------------------
    def setup(self) -> None:
        """Check ``self.arrays`` (raise ValueError) and precompute what correction needs."""

    @classmethod
    def fit_residual(cls, position_m: np.ndarray, design: np.ndarray, residual: np.ndarray,
                     params: dict) -> tuple[dict[str, np.ndarray], dict]:
        """Fit to (S, 3) measured positions, (S, 35) designs, (S, 6) residuals.

        May fill in ``params`` chosen from the data (e.g. a polynomial degree); they are stored.
        """
        raise NotImplementedError

    def residual(self, position_m: np.ndarray, design: np.ndarray) -> np.ndarray:
        """(N, 6) residual corrections at (N, 3) measured positions and (N, 35) designs."""
        raise NotImplementedError

    def residual_one(self, x: float, y: float, z: float, monomials: np.ndarray) -> np.ndarray:
        """(6,) residual correction at one measured position from the (100,) orientation
        monomials of :func:`~arreg.calib.orientation_features.quadratic_monomials_one`."""
        design = DESIGN_FROM_MONOMIALS @ monomials
        return self.residual(np.array([[x, y, z]]), design[None])[0]

    # --- fitting --------------------------------------------------------------------------
    @classmethod
    def fit(cls, data: TrainingData, metadata: dict, **params) -> "OrientationResidualModel":
        """Backfitting: the table, then the residual model on what it leaves, then (``backfit``
        times) the table again on the samples with the residual model's part removed, and so on.

        Without it the 3D table averages each neighbourhood's orientation-dependent errors,
        which with few samples per cell is noise the residual model then has to undo.

        The residual model is fitted to the samples inside the table (every corner of their
        cell computed from samples): at the edge of sparse data a filled cell's correction is
        an extrapolation, and fitting to it would feed the extrapolation back into the table.
        """
        own, base_params = split_params(params, {**COMMON_DEFAULTS, **cls.defaults()})
        if not (isinstance(own["backfit"], (int, np.integer)) and 0 <= own["backfit"] <= 10):
            raise ValueError(f"backfit must be an integer in 0..10, got {own['backfit']!r}")
        p, q = data.measured_position_m, data.measured_quat_wxyz
        true_p = p + data.position_delta_m
        true_q = apply_orientation_error(q, data.error_quat_wxyz, data.error_frame)
        base_data, extras = data, {}
        for _ in range(own["backfit"] + 1):
            base = LutModel.fit(base_data, {**metadata, "method": LutModel.method}, **base_params)
            p1, q1 = base.correct(p, q)
            design = orientation_design(q1)
            target = np.concatenate([true_p - p1, rot.rotvec_from_quat(orientation_error(q1, true_q, "world"))],
                                    axis=1)
            use = base.inside(p)
            if use.sum() < N_FEATURES:  # hardly any cell computed from samples: use them all
                use = np.ones(len(p), bool)
            arrays, extra = cls.fit_residual(p[use], design[use], target[use], own)
            extras.update(extra)  # e.g. a degree chosen in the first round is kept with its scores
            model = cls({**metadata, "params": own, "base": base.metadata, **extras}, base, arrays)
            base_data = _without_residual(data, true_q, model.residual(p, design))
        return model

    @classmethod
    def defaults(cls) -> dict:
        """The method's own parameters (besides ``backfit`` and the base table's ``lut_*``)."""
        raise NotImplementedError

    # --- the interface --------------------------------------------------------------------
    def correct(self, position_m: np.ndarray, quat_wxyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Corrected positions (N, 3) m and quaternions (N, 4) from measured ones."""
        p, q = self.base.correct(position_m, quat_wxyz)
        r = self.residual(np.asarray(position_m, float).reshape(-1, 3), orientation_design(q))
        return p + r[:, :3], apply_orientation_error(q, rot.quat_from_rotvec(r[:, 3:]), "world")

    def correct_one(self, position_m, quat_wxyz) -> tuple[np.ndarray, np.ndarray]:
        """One reading (3,), (4,) -> corrected (3,), (4,); scalar code where numpy's call overhead dominates."""
        x, y, z = (float(v) for v in position_m)
        q = [float(v) for v in quat_wxyz]
        if self.base.corners == "slerp":  # the base's scalar path, without its array round trip
            dx, dy, dz, *err = self.base.table.interpolate_one(x, y, z)
            q1 = _compose_one(q, err, self._local)
            p1 = (x + dx, y + dy, z + dz)
        else:
            p1, q1 = self.base.correct_one((x, y, z), q)
            p1, q1 = p1.tolist(), q1.tolist()
        r = self.residual_one(x, y, z, quadratic_monomials_one(q1)).tolist()
        e = _quat_from_rotvec_one(r[3:])
        return (np.array((p1[0] + r[0], p1[1] + r[1], p1[2] + r[2])),
                np.array(_compose_one(q1, e, local=False)))

    def correction_at(self, position_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The orientation-independent part: the base table's correction."""
        return self.base.correction_at(position_m)

    def inside(self, position_m: np.ndarray) -> np.ndarray:
        return self.base.inside(position_m)

    def inside_one(self, position_m) -> bool:
        return self.base.inside_one(position_m)

    def to_arrays(self) -> dict[str, np.ndarray]:
        return {**{_BASE_PREFIX + k: v for k, v in self.base.to_arrays().items()}, **self.arrays}

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray], metadata: dict) -> "OrientationResidualModel":
        if "base" not in metadata:
            raise ValueError("metadata has no 'base' table description")
        base_arrays = {k[len(_BASE_PREFIX):]: v for k, v in arrays.items() if k.startswith(_BASE_PREFIX)}
        base = LutModel.from_arrays(base_arrays, metadata["base"])
        return cls(metadata, base, arrays)


def _quat_from_rotvec_one(rotvec: list[float]) -> tuple[float, float, float, float]:
    """Unit quaternion of one rotation vector (rad), pure Python."""
    angle = math.sqrt(rotvec[0] ** 2 + rotvec[1] ** 2 + rotvec[2] ** 2)
    # sin(θ/2)/θ -> 1/2 as θ -> 0 (the Taylor term keeps it exact to 1e-16 for tiny angles)
    k = math.sin(angle / 2) / angle if angle > 1e-8 else 0.5 - angle * angle / 48
    return math.cos(angle / 2), rotvec[0] * k, rotvec[1] * k, rotvec[2] * k


def _compose_one(q: list[float], error: list[float], local: bool) -> list[float]:
    """``q ⊗ error`` (local) or ``error ⊗ q`` (world), renormalised; pure Python."""
    (w1, x1, y1, z1), (w2, x2, y2, z2) = (q, error) if local else (error, q)
    out = (w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
           w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2)
    n = 1.0 / math.sqrt(out[0] ** 2 + out[1] ** 2 + out[2] ** 2 + out[3] ** 2)
    return [v * n for v in out]


def check_coefficients(name: str, array: np.ndarray, lead_shape: tuple[int, ...]) -> None:
    """Raise ValueError unless ``array`` is finite with shape ``lead_shape + (35, 6)``."""
    want = tuple(lead_shape) + (N_FEATURES, N_OUT)
    if array.shape != want:
        raise ValueError(f"array {name} has shape {array.shape}, expected {want}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"array {name} holds non-finite values")
