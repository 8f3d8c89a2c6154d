"""Loop calibration on collected (or simulated) samples, judged against the simulator's truth.

:func:`calibrate_loop` estimates the auxiliary transforms from quiet samples and checks the
closed loop; :func:`errors_vs_truth` compares each estimate with the lab's true transforms;
:func:`recalibration_study` is the paper's future-work idea — rebuild the table after
re-running the auxiliary calibration on LUT-corrected readings — with its measured effect.
"""
from __future__ import annotations

import numpy as np

from arreg.calib import rotations as rot
from arreg.calib.auxiliary import AuxiliaryTransforms
from arreg.calib.loop_calibration import LOOP, LoopCalibration, calibrate_hand_eye_loop, calibrate_paper_loop
from arreg.calib.transforms import Pose, invert_transform, pq_from_transform, transform_from_pq
from arreg.app.collection.paired import PairedSamples


def quiet(samples: PairedSamples, aux: AuxiliaryTransforms) -> np.ndarray:
    """Samples within the paper's noise cut-offs (tracker and truth)."""
    return samples.sample_set(aux).quiet_mask()


def calibrate_loop(samples: PairedSamples, procedure: str = "hand-eye", count: int | None = 200,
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

