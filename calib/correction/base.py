"""The correction interface every method implements, and building a model by method name.

A model maps a *measured* receiver2transmitter pose to a corrected one. Methods differ
only in how they represent the correction as a function of the measured position:
``correction_at(position_m) -> (delta_m, error_wxyz)``, where the corrected position is
``measured + delta`` (transmitter frame) and the corrected rotation applies
``error_wxyz`` on the side given by the model's error frame
(:mod:`arreg.calib.correction.error_frame`).

Adding a method: write a module in this package with a subclass that sets ``method``,
implements ``fit``, ``correction_at``, ``inside``, ``to_arrays``/``from_arrays``, is
decorated with :func:`register`, and is listed in
:data:`arreg.calib.correction.registry.METHODS`; :func:`build_model`, the file format and
the CLI then find it by name.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from arreg.calib.correction.error_frame import DEFAULT_ERROR_FRAME, check_error_frame
from arreg.calib.correction.orientation_error import apply_orientation_error, orientation_error
from arreg.calib.correction.registry import method_class
from arreg.calib.noise_cutoffs import MAX_NOISE_ORI, MAX_NOISE_POS_M, TRUTH_MAX_NOISE_ORI, TRUTH_MAX_NOISE_POS_M
from arreg.calib.samples import SampleSet

@dataclass
class TrainingData:
    """Quiet samples turned into corrections, all (S, ...) arrays in the transmitter frame."""

    measured_position_m: np.ndarray  # (S, 3)
    measured_quat_wxyz: np.ndarray  # (S, 4)
    position_delta_m: np.ndarray  # (S, 3) true - measured
    error_quat_wxyz: np.ndarray  # (S, 4) w >= 0, see error_frame
    error_frame: str

    @classmethod
    def from_samples(cls, samples: SampleSet, error_frame: str) -> "TrainingData":
        return cls(samples.tracker_position_m, samples.tracker_quat_wxyz,
                   samples.truth_position_m - samples.tracker_position_m,
                   orientation_error(samples.tracker_quat_wxyz, samples.truth_quat_wxyz, error_frame),
                   error_frame)


class CorrectionModel:
    """Measured -> corrected receiver2transmitter poses; one subclass per method."""

    method: str = ""
    NO_BOUND = "model has no error bound: rebuild it with 'arreg lut build'"

    def __init__(self, metadata: dict):
        self.metadata = metadata
        self.error_frame = check_error_frame(metadata.get("error_frame", DEFAULT_ERROR_FRAME))
        # the calibrated 95 % bound (arreg.calib.correction.error_bound.ErrorBound); None for
        # models built without one (bound=False) and for files written before bounds existed
        self.bound = None

    # --- what a method implements ---------------------------------------------------------
    @classmethod
    def fit(cls, data: TrainingData, metadata: dict, **params) -> "CorrectionModel":
        raise NotImplementedError

    def correction_at(self, position_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Position deltas (N, 3) m and error quaternions (N, 4) at measured positions (N, 3)."""
        raise NotImplementedError

    def inside(self, position_m: np.ndarray) -> np.ndarray:
        """(N,) bool: the measured positions lie within the calibrated data."""
        raise NotImplementedError

    def to_arrays(self) -> dict[str, np.ndarray]:
        raise NotImplementedError

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray], metadata: dict) -> "CorrectionModel":
        """Rebuild from :meth:`to_arrays`; raise ValueError naming what is inconsistent."""
        raise NotImplementedError

    # --- shared ---------------------------------------------------------------------------
    def correct(self, position_m: np.ndarray, quat_wxyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Corrected positions (N, 3) m and quaternions (N, 4) from measured ones."""
        p = np.asarray(position_m, dtype=float).reshape(-1, 3)
        q = np.asarray(quat_wxyz, dtype=float).reshape(-1, 4)
        if len(p) != len(q):
            raise ValueError(f"{len(p)} positions but {len(q)} quaternions")
        delta, err = self.correction_at(p)
        return p + delta, apply_orientation_error(q, err, self.error_frame)

    def correct_one(self, position_m, quat_wxyz) -> tuple[np.ndarray, np.ndarray]:
        """One reading: position (3,), quaternion (4,) -> corrected (3,), (4,). Methods read
        per frame override it with scalar code where numpy's call overhead dominates."""
        p, q = self.correct(np.asarray(position_m, float)[None], np.asarray(quat_wxyz, float)[None])
        return p[0], q[0]

    def inside_one(self, position_m) -> bool:
        """:meth:`inside` for one position (3,); overridden like :meth:`correct_one`."""
        return bool(self.inside(np.asarray(position_m, float)[None])[0])

    def correct_with_bound(self, position_m, quat_wxyz) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Corrected (N, 3) m, (N, 4) and the 95 % bounds on their remaining error, (N,) m and
        (N,) rad, predicted at the measured poses. ValueError when the model has no bound."""
        if self.bound is None:
            raise ValueError(self.NO_BOUND)
        p, q = self.correct(position_m, quat_wxyz)
        pos95, ori95 = self.bound.predict(position_m, quat_wxyz)
        return p, q, pos95, ori95

    def correct_one_with_bound(self, position_m, quat_wxyz) -> tuple[np.ndarray, np.ndarray, float, float]:
        """:meth:`correct_with_bound` for one reading: (3,), (4,), m, rad."""
        if self.bound is None:
            raise ValueError(self.NO_BOUND)
        p, q = self.correct_one(position_m, quat_wxyz)
        pos95, ori95 = self.bound.predict_one(position_m, quat_wxyz)
        return p, q, pos95, ori95


def build_model(method: str, samples: SampleSet, *, error_frame: str = DEFAULT_ERROR_FRAME,
                max_noise_pos: float = MAX_NOISE_POS_M, max_noise_ori: float = MAX_NOISE_ORI,
                truth_max_noise_pos: float = TRUTH_MAX_NOISE_POS_M,
                truth_max_noise_ori: float = TRUTH_MAX_NOISE_ORI,
                provenance: dict | None = None, bound: bool = True, on_fold=None, **params) -> CorrectionModel:
    """Reject noisy samples with the paper's §3.2 cut-offs, then fit ``method``.

    ``params`` go to the method (e.g. ``resolution``, ``sigma`` for ``lut``);
    ``provenance`` (input file hash, receiver serial, lab, seed) is stored in the metadata.
    ``bound``: also learn the calibrated 95 % error bound (:mod:`bound_fit`: the method is
    refitted once per cross-validation fold, so this costs about five more fits); False skips
    it (inside cross-validation loops). ``on_fold(i, folds)`` reports the bound's progress.
    """
    cls = method_class(method)
    check_error_frame(error_frame)
    quiet = samples.quiet_mask(max_noise_pos, max_noise_ori, truth_max_noise_pos, truth_max_noise_ori)
    if quiet.sum() == 0:
        raise ValueError(f"no sample passes the noise cut-offs ({len(samples)} samples, all rejected)")
    data = TrainingData.from_samples(samples.subset(quiet), error_frame)
    metadata = {
        "method": method, "error_frame": error_frame,
        "noise_cutoffs": {"max_noise_pos": max_noise_pos, "max_noise_ori": max_noise_ori,
                          "truth_max_noise_pos": truth_max_noise_pos, "truth_max_noise_ori": truth_max_noise_ori},
        "samples_total": int(len(samples)), "samples_used": int(quiet.sum()),
        "samples_rejected": int(len(samples) - quiet.sum()),
        "receiver_serial": "unknown",  # corrections are per receiver; callers pass the real one
        **(provenance or {}),
    }
    model = cls.fit(data, metadata, **params)
    if bound:
        from arreg.calib.correction.bound_fit import fit_bound

        model.bound = fit_bound(cls, model, samples.subset(quiet), data, metadata, params, on_fold=on_fold)
    return model
