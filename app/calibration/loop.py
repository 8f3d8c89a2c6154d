"""The transformation loop's auxiliary transforms from paired samples (what ``arreg loop calibrate`` runs).

The paper's §3.5 loop closes the truth tracker's readings into the magnetic tracker's frame
through two transforms no instrument measures: ``receiver2tip`` and ``base2transmitter``.
Samples come from a collection journal (:func:`journal_samples`) or a session simulated
straight from the lab (:func:`simulated_samples`). :func:`calibrate_loop` keeps the quiet
samples, estimates the transforms (:func:`solve_loop`: AX = YB, or the paper's square
touches), closes the loop over every sample (:func:`loop_check`) and, on a simulated lab,
compares each estimate with the truth (:func:`errors_vs_truth`) and can measure the paper's
future-work idea (:func:`recalibration_study`): rebuild the table after re-running the
auxiliary calibration on LUT-corrected readings.

Names: the loop is written for the paper's Faro arm, whose ``tip`` carries the receiver and
whose ``base`` is fixed to the transmitter. Any truth tracker fills the same two roles; for an
optical tracker streaming a marker on the receiver's body (a freehand journal,
:mod:`arreg.app.collection.freehand`, truth rows ``marker2tracker``) the **marker plays the tip**
and the **optical tracker plays the base**:

=====================  ===================================
auxiliary-transforms   optical tracker
=====================  ===================================
``receiver2tip``       ``receiver2marker`` = inverse of ``marker2receiver``
``base2transmitter``   ``tracker2transmitter``
=====================  ===================================

The auxiliary-transforms JSON keeps the Faro names (so ``arreg collect --aux`` and ``arreg
import`` read it unchanged); the report of such a journal adds ``optical`` with the transforms
under their own names.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from arreg.app.collection.paired import PairedSamples
from arreg.calib import rotations as rot
from arreg.calib.auxiliary import AuxiliaryTransforms
from arreg.calib.errors import InputError
from arreg.calib.importers.auxiliary_json import aux_to_json, save_auxiliary
from arreg.calib.loop_calibration import LOOP, LoopCalibration, calibrate_hand_eye_loop, calibrate_paper_loop
from arreg.calib.transforms import Pose, invert_transform, pq_from_transform, transform_from_pq

if TYPE_CHECKING:
    from arreg.tracking.sim.lab import Lab

def quiet(samples: PairedSamples, aux: AuxiliaryTransforms) -> np.ndarray:
    """Samples within the paper's noise cut-offs (tracker and truth)."""
    return samples.sample_set(aux).quiet_mask()


def solve_loop(samples: PairedSamples, procedure: str = "hand-eye", count: int | None = 200,
               max_distance_m: float | None = None, method: str = "auto", square=None) -> LoopCalibration:
    """Estimate ``receiver2tip`` and ``base2transmitter`` from per-sample averaged poses.

    ``square`` = (corners in Frame, touched in base, FOB at corners) for the paper's procedure.
    """
    tip2base, fob = samples.averaged()
    if procedure == "hand-eye":
        return calibrate_hand_eye_loop(tip2base, fob, count, max_distance_m, method)
    if procedure == "paper":
        if square is None:
            raise ValueError("the paper's procedure needs square-touch data (simulated labs only)")
        return calibrate_paper_loop(tip2base, fob, *square, count=count, max_distance_m=max_distance_m)
    raise ValueError(f"unknown procedure {procedure!r} (hand-eye or paper)")


def pose_error(estimate: Pose, truth: Pose) -> dict:
    """Position (mm) and rotation (deg) of ``truth^-1 · estimate``."""
    d = invert_transform(truth.as_matrix()) @ estimate.as_matrix()
    return {"position_mm": float(1000 * np.linalg.norm(d[:3, 3])),
            "angle_deg": float(rot.angle_between_deg(rot.quat_from_matrix(d[:3, :3]), rot.IDENTITY_WXYZ))}


def errors_vs_truth(cal: LoopCalibration, faro) -> dict:
    """Each estimated transform against the simulated arm's true one."""
    out = {"receiver2tip": pose_error(cal.aux.receiver2tip, faro.receiver2tip),
           "base2transmitter": pose_error(cal.aux.base2transmitter, faro.base2transmitter)}
    if cal.frame2base is not None:
        true_frame2base = faro.base2transmitter.inverse() @ faro.frame2transmitter
        out["frame2base"] = pose_error(Pose.from_matrix(cal.frame2base.a2b, "frame", "base"), true_frame2base)
    return out


def loop_check(cal: LoopCalibration, samples: PairedSamples, sigmas: float = 3.0) -> dict:
    """Close the loop over the poses used and over all samples; tolerance = ``sigmas`` × residual RMS."""
    tip2base, fob = samples.averaged()
    tol_m = sigmas * float(np.sqrt(np.mean(cal.residuals.translation_m ** 2)))
    tol_deg = sigmas * float(np.sqrt(np.mean(cal.residuals.rotation_deg ** 2)))
    graph = cal.graph().add("tip", "base", tip2base).add("receiver", "transmitter", fob)
    check = graph.check_loop(LOOP, tol_m, tol_deg)
    within = (check.position_m <= tol_m) & (check.angle_deg <= tol_deg)
    used = np.zeros(len(samples), bool)
    used[cal.used] = True
    return {"tolerance_mm": 1000 * tol_m, "tolerance_deg": tol_deg,
            "used_within_tolerance": float(within[used].mean()),
            "all_within_tolerance": float(within.mean()),
            "all_median_mm": float(1000 * np.median(check.position_m)),
            "all_median_deg": float(np.median(check.angle_deg))}


def recalibration_study(samples: PairedSamples, faro, build, count: int | None, max_distance_m: float | None,
                        method: str) -> dict:
    """The paper's future-work option, measured on held-out samples.

    Even samples train, odd samples test. Pass 1: table from the first auxiliary transforms.
    Pass 2: re-run the hand-eye calibration on pass-1-corrected readings, rebuild the table.
    Both tables (and one built with the true loop, the bound) are judged on the test samples
    against the simulator's TRUE loop.
    ``build(sample_set) -> CorrectionModel`` builds a table (e.g. ``arreg.calib.correction.build_model``).
    """
    train, test = samples.subset(samples.sample_id % 2 == 0), samples.subset(samples.sample_id % 2 == 1)
    true_aux = AuxiliaryTransforms(faro.receiver2tip, faro.base2transmitter)
    tip2base, fob = train.averaged()
    first = calibrate_hand_eye_loop(tip2base, fob, count, max_distance_m, method)
    table1 = build(train.sample_set(first.aux))
    cp, cq = table1.correct(*pq_from_transform(fob))
    second = calibrate_hand_eye_loop(tip2base, transform_from_pq(cp, cq), count, max_distance_m, method)
    table2 = build(train.sample_set(second.aux))
    truth = test.sample_set(true_aux)
    truth = truth.subset(truth.quiet_mask())
    out = {}
    # The simulator's true loop gives the bound: the table error that no loop calibration removes.
    table0 = build(train.sample_set(true_aux))
    for name, aux, table in (("first_pass", first.aux, table1), ("recalibrated", second.aux, table2),
                             ("true_loop", true_aux, table0)):
        inside = table.inside(truth.tracker_position_m)
        s = truth.subset(inside)
        cp, cq = table.correct(s.tracker_position_m, s.tracker_quat_wxyz)
        out[name] = {
            "aux_errors": {"receiver2tip": pose_error(aux.receiver2tip, faro.receiver2tip),
                           "base2transmitter": pose_error(aux.base2transmitter, faro.base2transmitter)},
            "test_samples": int(inside.sum()),
            "uncorrected_position_mm_mean": float(1000 * np.mean(np.linalg.norm(s.tracker_position_m
                                                                              - s.truth_position_m, axis=1))),
            "uncorrected_orientation_deg_mean": float(np.mean(rot.angle_between_deg(s.tracker_quat_wxyz,
                                                                                     s.truth_quat_wxyz))),
            "corrected_position_mm_mean": float(1000 * np.mean(np.linalg.norm(cp - s.truth_position_m, axis=1))),
            "corrected_orientation_deg_mean": float(np.mean(rot.angle_between_deg(cq, s.truth_quat_wxyz)))}
    out["aux_recalibrated"] = second.aux
    return out


# --- the workflow -----------------------------------------------------------------------------

@dataclass(frozen=True)
class LoopSamples:
    """Paired samples to calibrate from, the simulated lab they were taken in (its truth and
    square touches; None for a real collection), where they came from (``provenance``), and the
    journal they were read from (named in errors)."""

    samples: PairedSamples
    lab: Lab | None
    provenance: dict
    journal: str | None = None


def _load_lab(name: str | os.PathLike | None):
    if not name:
        return None
    from arreg.tracking.resources import lab_path
    from arreg.tracking.sim.lab import Lab

    return Lab.from_toml(lab_path(name))


def journal_samples(journal: str | os.PathLike, lab: str | None = None) -> LoopSamples:
    """Every committed sample of a collection journal (``arreg collect``).

    ``lab`` (a name or TOML) is the simulated lab the journal was collected in; by default the
    journal's own when it was collected on a ``sim://`` port, else none (a real collection).
    """
    samples, meta = PairedSamples.from_journal(journal)
    if lab is None and str(meta.get("port", "")).startswith("sim://"):
        lab = meta.get("lab")
    provenance = {"journal": os.fspath(journal), "seed": meta.get("seed"), "lab": meta.get("lab")}
    names = meta.get("truth", {}).get("names")
    if names:  # a truth device other than the Faro arm: which of its frames plays tip and base
        provenance["truth_names"] = names
    return LoopSamples(samples, _load_lab(lab), provenance, os.fspath(journal))


def simulated_samples(lab: str, n_samples: int = 2000, seed: int = 0) -> LoopSamples:
    """A session of ``n_samples`` straight from the simulated lab ``lab`` (a name or TOML)."""
    provenance = {"simulated": True, "lab": lab, "seed": seed, "samples": n_samples}
    the_lab = _load_lab(lab)
    return LoopSamples(PairedSamples.simulate(the_lab, n_samples, seed), the_lab, provenance)


@dataclass(frozen=True)
class LoopResult:
    """The estimated loop and how well it closes; on a simulated lab its errors against the truth
    and, when asked for, the recalibration study (without its transforms)."""

    calibration: LoopCalibration
    samples: int
    quiet_samples: int
    max_used_distance_m: float
    loop_check: dict
    provenance: dict
    errors_vs_truth: dict | None = None
    recalibration: dict | None = None

    @property
    def aux(self) -> AuxiliaryTransforms:
        return self.calibration.aux

    def to_json(self) -> dict:
        """The loop report: transforms in the one pose shape, residuals, loop check, provenance, ..."""
        cal = self.calibration
        out = {"procedure": cal.procedure, "samples": self.samples, "quiet_samples": self.quiet_samples,
               "poses_used": len(cal.used), "max_used_distance_m": self.max_used_distance_m, **aux_to_json(cal.aux),
               "residuals": cal.residuals.summary(), "loop_check": self.loop_check, "provenance": self.provenance}
        if cal.frame2base is not None:
            out["frame2base_rms_mm"] = 1000 * cal.frame2base.rms_m
            out["frame2transmitter_rms_mm"] = 1000 * cal.frame2transmitter.rms_m
        if self.provenance.get("truth_names", {}).get("tip") == "marker":
            out["optical"] = optical_names(cal.aux)
        if self.errors_vs_truth is not None:
            out["errors_vs_truth"] = self.errors_vs_truth
        if self.recalibration is not None:
            out["recalibration"] = self.recalibration
        return out

    def save(self, path: str | os.PathLike) -> None:
        """The auxiliary-transforms file (``arreg collect --aux``, ``arreg import``) with the report's
        other keys beside the transforms, atomically."""
        report = self.to_json()
        save_auxiliary(path, self.aux, {k: v for k, v in report.items() if k not in ("receiver2tip", "base2transmitter")})


def optical_names(aux: AuxiliaryTransforms) -> dict:
    """The loop of an optical truth tracker under its own names (see the module docstring)."""
    from arreg.calib.pose_json import pose_to_json

    return {"marker2receiver": pose_to_json(aux.receiver2tip.inverse()),
            "tracker2transmitter": pose_to_json(aux.base2transmitter)}


def calibrate_loop(source: LoopSamples, procedure: str = "hand-eye", count: int | None = 200,
                   max_distance_m: float | None = None, method: str = "auto", square_m: float = 0.6, seed: int = 0,
                   recalibrate: bool = False) -> LoopResult:
    """Estimate the loop from ``source``'s quiet samples (the ``count`` nearest the transmitter,
    within ``max_distance_m``), check it, and judge it against the simulator's truth when there is one.

    ``procedure`` ``hand-eye`` solves AX = YB with ``method``; ``paper`` uses the simulated lab's
    touches of a square of side ``square_m`` (random stream ``seed``). ``recalibrate`` also runs
    :func:`recalibration_study` (simulated labs only). Too few samples, or samples the procedure
    cannot use, are an :class:`InputError` naming the journal.
    """
    samples, lab = source.samples, source.lab
    if procedure == "paper" and lab is None:
        raise ValueError("the paper's procedure needs the simulated lab's square touches")
    if recalibrate and lab is None:
        raise ValueError("measuring the effect of recalibrating needs the simulator's truth")
    truth_aux = AuxiliaryTransforms(lab.faro.receiver2tip, lab.faro.base2transmitter) if lab is not None else None
    # Noise cut-offs need the truth closed by *some* loop; the tracker's share does not depend on it.
    quiet_set = samples.subset(quiet(samples, truth_aux or AuxiliaryTransforms.identity()))
    if len(quiet_set) < 3:
        raise InputError(source.journal, None, f"only {len(quiet_set)} quiet samples: need at least 3")
    square = None
    if procedure == "paper":
        from arreg.app.collection.sim_placement import touch_square
        square = touch_square(lab, square_m, np.random.default_rng([seed, 2**31]))
    try:
        cal = solve_loop(quiet_set, procedure, count, max_distance_m, method, square)
    except ValueError as exc:
        raise InputError(source.journal, None, str(exc)) from None
    recalibration = None
    if recalibrate:
        from arreg.calib.correction import build_model
        recalibration = recalibration_study(quiet_set, lab.faro, lambda s: build_model("lut", s, bound=False), count,
                                            max_distance_m, method)
        recalibration.pop("aux_recalibrated")
    return LoopResult(cal, len(samples), len(quiet_set),
                      float(np.linalg.norm(quiet_set.averaged()[1][cal.used, :3, 3], axis=1).max()),
                      loop_check(cal, quiet_set), source.provenance,
                      errors_vs_truth(cal, lab.faro) if lab is not None else None, recalibration)
