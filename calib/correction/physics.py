"""Method ``physics``: the device's measurement model fitted to the samples, then a data-driven
method on what it leaves.

1. **Measurement model** (:mod:`arreg.calib.physics.measurement_model`): the receiver's coil
   matrix, the transmitter's, a floor image dipole and (if the held-out fold prefers it) an
   affine background field, fitted by robust least squares to the pairs (true pose, reported
   pose) through the device's own ideal-dipole solver. Every sample informs these 19 (55)
   numbers whatever its orientation, so the orientation-dependent error (the receiver's coils)
   is corrected at orientations the samples never had.
2. **Inversion** (:mod:`arreg.calib.physics.pose_inversion`): a reading is corrected to the
   pose whose predicted measurement the solver would have reported as it.
3. **Residual** (``residual``, default ``lut``): that method fitted to what the model leaves,
   indexed by the *measured* position (so :meth:`inside` and the error bound see what every
   method sees): corrected position ``p_phys + (R(p_m, q_phys) − p_m)``, rotation the residual
   method's correction of ``q_phys``.

**Fallback.** A held-out fold (spatially blocked, 1/5 of the samples) decides: the model is
kept only if its fit is well conditioned and physics + residual beats the residual method alone
on the held-out samples, in position and in orientation. Otherwise the model is the
``fallback`` method (default ``orientation-poly``, the best data-driven method) fitted to the
raw samples, and ``metadata["physics"]`` says why (``accepted`` false, ``reason``). The
figures of either case (fitted parameters with standard deviations, how much of the error
each stage removes) are in ``metadata["physics"]``; ``benchmarks/RESULTS.md`` ("Physics") has
the evaluation.

Parameters: ``residual``, ``fallback`` (method names), ``validate`` (False skips the held-out
check and always keeps the model), ``background`` (True / False: with or without the model's
affine background field; None, the default: whichever predicts the held-out fold better), and
the 3D table's options spelled ``lut_<name>``, given to the residual and fallback methods.
"""
from __future__ import annotations

import numpy as np

from arreg.calib import rotations as rot
from arreg.calib.correction.base import CorrectionModel, TrainingData
from arreg.calib.correction.folds import spatial_folds
from arreg.calib.correction.orientation_error import apply_orientation_error, orientation_error
from arreg.calib.correction.registry import method_class, register
from arreg.calib.physics.measurement_model import (N_PARAMS, MeasurementParams, ModelFit, PairedReadings,
                                                  fit_measurement_model)
from arreg.calib.physics.pose_inversion import PoseInverter

DEFAULTS = {"residual": "lut", "fallback": "orientation-poly", "validate": True, "background": None}
MIN_RANGE_M = 0.1  # closer to the transmitter the dipole model's r^-3 is no model of a real coil
MAX_CONDITION = 1e6  # of the column-normalised Jacobian: above it some parameter is not identified
MAX_RECEIVER_STD = 0.01  # a coil-matrix entry known worse than 1 % does not correct anything
_PREFIX = "residual_"


def _split_params(params: dict) -> tuple[dict, dict]:
    own = {k: v for k, v in params.items() if not k.startswith("lut_")}
    unknown = set(own) - set(DEFAULTS)
    if unknown:
        raise ValueError(f"unknown parameter(s): {', '.join(sorted(unknown))} "
                         f"(known: {', '.join(sorted(DEFAULTS))}, and lut_<param> for the 3D table)")
    own = {**DEFAULTS, **own}
    for key in ("residual", "fallback"):
        if own[key] == "physics":
            raise ValueError(f"{key} must be a data-driven method, not 'physics'")
        method_class(own[key])  # ValueError for an unknown name
    return own, {k: v for k, v in params.items() if k.startswith("lut_")}


def _method_params(method: str, table: dict) -> dict:
    """The table options in the form ``method`` takes them (``lut`` unprefixed)."""
    if method == "lut":
        return {k[4:]: v for k, v in table.items()}
    return dict(table) if method.startswith("orientation-") else {}


def _fit_data_driven(method: str, data: TrainingData, metadata: dict, table: dict) -> CorrectionModel:
    return method_class(method).fit(data, {**metadata, "method": method}, **_method_params(method, table))


def _true_poses(data: TrainingData) -> tuple[np.ndarray, np.ndarray]:
    return (data.measured_position_m + data.position_delta_m,
            apply_orientation_error(data.measured_quat_wxyz, data.error_quat_wxyz, data.error_frame))


def _paired(data: TrainingData, use: np.ndarray) -> PairedReadings:
    true_p, true_q = _true_poses(data)
    return PairedReadings(true_p[use], rot.matrix_from_quat(true_q[use]), data.measured_position_m[use],
                          rot.matrix_from_quat(data.measured_quat_wxyz[use]))


def _residual_data(data: TrainingData, inverter: PoseInverter) -> tuple[TrainingData, np.ndarray, np.ndarray]:
    """What the model leaves, as training data indexed by the measured position."""
    true_p, true_q = _true_poses(data)
    p_phys, q_phys = inverter.invert(data.measured_position_m, data.measured_quat_wxyz)
    return (TrainingData(data.measured_position_m, q_phys, true_p - p_phys,
                         orientation_error(q_phys, true_q, data.error_frame), data.error_frame), p_phys, q_phys)


def _errors(p, q, true_p, true_q) -> dict:
    """Mean position (mm) and orientation (deg) error."""
    return {"position_mm": float(1e3 * np.linalg.norm(p - true_p, axis=1).mean()),
            "orientation_deg": float(rot.angle_between_deg(q, true_q).mean())}


def _fit_physics(data: TrainingData, use: np.ndarray, start: MeasurementParams | None, background: bool) -> ModelFit:
    return fit_measurement_model(_paired(data, use), initial=start, background=background)


def _identified(fit: ModelFit) -> str | None:
    """Why the fit cannot be trusted, or None."""
    if not np.isfinite(fit.condition) or fit.condition > MAX_CONDITION:
        return f"parameters not identifiable (Jacobian condition {fit.condition:.3g} > {MAX_CONDITION:g})"
    worst = float(np.max(fit.std[:9]))
    if not worst <= MAX_RECEIVER_STD:
        return f"receiver coil matrix not determined (standard deviation {worst:.3g} > {MAX_RECEIVER_STD})"
    return None


def _subset(data: TrainingData, mask: np.ndarray) -> TrainingData:
    return TrainingData(data.measured_position_m[mask], data.measured_quat_wxyz[mask], data.position_delta_m[mask],
                        data.error_quat_wxyz[mask], data.error_frame)


@register
class PhysicsModel(CorrectionModel):
    """Arrays: ``theta`` (55,) the fitted measurement model (``PARAM_NAMES`` order of
    :mod:`~arreg.calib.physics.measurement_model`; the background's 36 are 0 when it is not
    used), ``theta_covariance`` (55, 55), and the residual (or fallback) model's, prefixed
    ``residual_``. ``accepted`` (from ``metadata["physics"]``) False: the model is the fallback
    method's, and the physics stage is skipped."""

    method = "physics"

    def __init__(self, metadata: dict, theta: np.ndarray, covariance: np.ndarray, residual: CorrectionModel):
        super().__init__(metadata)
        theta, covariance = np.asarray(theta, float), np.asarray(covariance, float)
        if theta.shape != (N_PARAMS,) or covariance.shape != (N_PARAMS, N_PARAMS):
            raise ValueError(f"array theta has shape {theta.shape} (want ({N_PARAMS},)) or theta_covariance "
                             f"{covariance.shape}")
        if residual.error_frame != self.error_frame:
            raise ValueError(f"residual model error frame {residual.error_frame!r} differs from {self.error_frame!r}")
        self.theta, self.covariance, self.residual = theta, covariance, residual
        self.accepted = bool(metadata.get("physics", {}).get("accepted", False))
        self.inverter = PoseInverter(MeasurementParams.from_vector(theta))

    # --- fitting --------------------------------------------------------------------------
    @classmethod
    def fit(cls, data: TrainingData, metadata: dict, **params) -> "PhysicsModel":
        own, table = _split_params(params)
        meta = {**metadata, "params": {**own, **table}}
        usable = np.linalg.norm(data.measured_position_m, axis=1) >= MIN_RANGE_M
        true_p, true_q = _true_poses(data)
        report: dict = {"samples_fitted": int(usable.sum())}
        reason, fit, start = None, None, None
        background = True if own["background"] is None else bool(own["background"])
        if usable.sum() < 4 * N_PARAMS:
            reason = f"{int(usable.sum())} samples at >= {MIN_RANGE_M} m from the transmitter: too few for the model"
        elif own["validate"]:
            reason, start, background, report["validation"] = cls._validate(data, usable, own, table, metadata)
        report["background"] = background
        if reason is None:
            fit = _fit_physics(data, usable, start, background)
            reason = _identified(fit)
            report["fit"] = fit.report()
        if reason is not None:
            report.update(accepted=False, reason=reason, method=own["fallback"])
            residual = _fit_data_driven(own["fallback"], data, metadata, table)
            theta, cov = MeasurementParams.ideal().to_vector(), np.zeros((N_PARAMS, N_PARAMS))
            if fit is not None:
                theta, cov = fit.params.to_vector(), fit.covariance
            return cls({**meta, "physics": report, "residual": residual.metadata}, theta, cov, residual)
        inverter = PoseInverter(fit.params)
        rdata, p_phys, q_phys = _residual_data(data, inverter)
        residual = _fit_data_driven(own["residual"], rdata, metadata, table)
        model = cls({**meta, "physics": {**report, "accepted": True, "reason": "", "method": own["residual"]},
                     "residual": residual.metadata}, fit.params.to_vector(), fit.covariance, residual)
        pc, qc = model.correct(data.measured_position_m, data.measured_quat_wxyz)
        model.metadata["physics"]["explained_training"] = _explained(
            _errors(data.measured_position_m, data.measured_quat_wxyz, true_p, true_q),
            _errors(p_phys, q_phys, true_p, true_q), _errors(pc, qc, true_p, true_q))
        return model

    @classmethod
    def _validate(cls, data, usable, own, table, metadata) -> tuple[str | None, MeasurementParams | None, bool, dict]:
        """Fit on 4/5 of the samples, compare with the residual method alone on the other 1/5.

        With ``background`` None both variants (with and without the background field) are
        fitted and the one with the smaller held-out error kept. Returns (why the model is
        refused or None, the kept fit's parameters, its background choice, the figures).
        """
        try:
            held = spatial_folds(data.measured_position_m, 5, 0.2) == 0
        except ValueError:
            held = np.arange(len(usable)) % 5 == 0
        train = ~held
        choices = (True, False) if own["background"] is None else (bool(own["background"]),)
        if (usable & train).sum() < 4 * N_PARAMS or held.sum() < 1:
            return None, None, choices[0], {"skipped": "too few samples for a held-out fold"}
        tdata, vdata = _subset(data, train), _subset(data, held)
        true_p, true_q = _true_poses(vdata)
        p_v, q_v = vdata.measured_position_m, vdata.measured_quat_wxyz
        alone = _fit_data_driven(own["residual"], tdata, metadata, table)
        base = _errors(*alone.correct(p_v, q_v), true_p, true_q)
        candidates = []
        for background in choices:
            fit = _fit_physics(tdata, usable[train], None, background)
            why = _identified(fit)
            if why is not None:
                candidates.append((np.inf, background, why, fit, None))
                continue
            inverter = PoseInverter(fit.params)
            rdata, _, _ = _residual_data(tdata, inverter)
            residual = _fit_data_driven(own["residual"], rdata, metadata, table)
            trial = cls({**metadata, "physics": {"accepted": True}, "residual": residual.metadata},
                        fit.params.to_vector(), fit.covariance, residual)
            scores = {"raw": _errors(p_v, q_v, true_p, true_q),
                      "physics": _errors(*inverter.invert(p_v, q_v), true_p, true_q),
                      "physics_residual": _errors(*trial.correct(p_v, q_v), true_p, true_q),
                      own["residual"] + "_alone": base}
            # position and orientation relative to the residual method alone, summed
            score = sum(scores["physics_residual"][k] / max(base[k], 1e-12) for k in base)
            candidates.append((score, background, None, fit, scores))
        score, background, why, fit, scores = min(candidates, key=lambda c: c[0])
        out = {"held_out_samples": int(held.sum()), "fit": fit.report(),
               "scores": {("background" if c[1] else "no_background"): (c[0] if np.isfinite(c[0]) else c[2])
                          for c in candidates}}
        if why is not None:
            return why, None, background, out
        ours = scores["physics_residual"]
        out.update(mean_errors=scores, explained=_explained(scores["raw"], scores["physics"], ours))
        worse = [k for k in ours if not ours[k] < base[k]]
        if worse:
            return (f"held-out {' and '.join(w.split('_')[0] for w in worse)} error not reduced: physics + "
                    f"{own['residual']} {', '.join(f'{ours[w]:.3g}' for w in worse)} vs {own['residual']} alone "
                    f"{', '.join(f'{base[w]:.3g}' for w in worse)}"), None, background, out
        return None, fit.params, background, out

    # --- the interface --------------------------------------------------------------------
    def correct(self, position_m, quat_wxyz) -> tuple[np.ndarray, np.ndarray]:
        p = np.asarray(position_m, dtype=float).reshape(-1, 3)
        q = np.asarray(quat_wxyz, dtype=float).reshape(-1, 4)
        if len(p) != len(q):
            raise ValueError(f"{len(p)} positions but {len(q)} quaternions")
        if not self.accepted:
            return self.residual.correct(p, q)
        p_phys, q_phys = self.inverter.invert(p, q)
        p_out, q_out = self.residual.correct(p, q_phys)
        return p_phys + (p_out - p), q_out

    def correct_one(self, position_m, quat_wxyz) -> tuple[np.ndarray, np.ndarray]:
        if not self.accepted:
            return self.residual.correct_one(position_m, quat_wxyz)
        p = np.asarray(position_m, dtype=float)
        p_phys, q_phys = self.inverter.invert_one(p, np.asarray(quat_wxyz, dtype=float))
        p_out, q_out = self.residual.correct_one(p, q_phys)
        return p_phys + (p_out - p), q_out

    def correction_at(self, position_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The residual method's position-indexed part (the physics depends on orientation too)."""
        return self.residual.correction_at(position_m)

    def inside(self, position_m: np.ndarray) -> np.ndarray:
        return self.residual.inside(position_m)

    def inside_one(self, position_m) -> bool:
        return self.residual.inside_one(position_m)

    def to_arrays(self) -> dict[str, np.ndarray]:
        return {"theta": self.theta, "theta_covariance": self.covariance,
                **{_PREFIX + k: v for k, v in self.residual.to_arrays().items()}}

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray], metadata: dict) -> "PhysicsModel":
        missing = {"theta", "theta_covariance"} - set(arrays)
        if missing:
            raise ValueError(f"missing array(s) {', '.join(sorted(missing))}")
        if "residual" not in metadata or "method" not in metadata["residual"]:
            raise ValueError("metadata has no 'residual' model description")
        inner = {k[len(_PREFIX):]: v for k, v in arrays.items() if k.startswith(_PREFIX)}
        residual = method_class(metadata["residual"]["method"]).from_arrays(inner, metadata["residual"])
        return cls(metadata, arrays["theta"], arrays["theta_covariance"], residual)


def _explained(raw: dict, physics: dict, both: dict) -> dict:
    """Mean errors after each stage and the share of the raw error each stage removes."""
    out = {}
    for k in raw:
        total = raw[k] if raw[k] > 0 else float("nan")
        out[k] = {"raw": raw[k], "after_physics": physics[k], "after_residual": both[k],
                  "share_physics": (raw[k] - physics[k]) / total, "share_residual": (physics[k] - both[k]) / total}
    return out
