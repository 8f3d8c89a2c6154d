"""``arreg loop calibrate``: the transformation loop's auxiliary transforms from paired samples."""
from __future__ import annotations

import json

from arreg.app.commands.arg_types import count, positive
from arreg.app.commands.outputs import output_file
from arreg.calib.errors import InputError

# a simulated session is held in memory (as arreg sim collect's, which has the same bound)
MAX_SIMULATED_SAMPLES = 100_000
MIN_POSES = 3  # AX=YB needs three poses (two independent rotations) at least

PROCEDURES = ("hand-eye", "paper")  # arreg.calib.loop_calibration.PROCEDURES, refused before numpy loads


def run_calibrate(args) -> int:
    if not args.journal and not args.lab:
        raise InputError(None, "arguments", "give a JOURNAL (arreg collect) or --lab to simulate a session")
    if args.output:
        output_file(args.output)  # before the journal is read or a session simulated
    from arreg.app.calibration import loop

    source = loop.journal_samples(args.journal, args.lab) if args.journal else \
        loop.simulated_samples(args.lab, args.samples, args.seed)
    if source.lab is None and args.procedure == "paper":
        raise InputError(None, "--procedure paper", "needs the simulated lab's square touches (--lab)")
    if source.lab is None and args.recalibrate:
        raise InputError(None, "--recalibrate", "measuring the effect needs the simulator's truth (--lab)")
    result = loop.calibrate_loop(source, args.procedure, args.count, args.max_distance, args.method, args.square,
                                 args.seed, args.recalibrate)
    if args.output:
        result.save(args.output)
    if args.json:
        print(json.dumps(result.to_json(), indent=2))
        return 0
    _print(result)
    return 0


def _fmt_pose(pose) -> str:
    import numpy as np

    from arreg.calib import rotations as rot

    e = np.degrees(rot.euler_zyx_from_quat(pose.quat_wxyz))
    p = pose.position_m
    return f"[{p[0]:+.4f} {p[1]:+.4f} {p[2]:+.4f}] m  zyx [{e[0]:+7.2f} {e[1]:+7.2f} {e[2]:+7.2f}] deg"


def _print(result) -> None:
    from arreg.calib.transforms import Pose

    report, cal = result.to_json(), result.calibration
    r = report["residuals"]
    print(f"loop calibration ({report['procedure']}): {report['poses_used']} of {report['quiet_samples']} quiet "
          f"samples used (nearest the transmitter, up to {report['max_used_distance_m']:.2f} m)")
    errors = report.get("errors_vs_truth", {})
    rows = [("receiver2tip", cal.aux.receiver2tip), ("base2transmitter", cal.aux.base2transmitter)]
    if cal.frame2base is not None:
        rows.append(("frame2base", Pose.from_matrix(cal.frame2base.a2b, "frame", "base")))
    for name, pose in rows:
        e = errors.get(name)
        err = f"   error vs truth {e['position_mm']:6.2f} mm {e['angle_deg']:5.2f} deg" if e else ""
        print(f"  {name:17s} {_fmt_pose(pose)}{err}")
    print(f"  residuals: translation rms {1000 * r['translation_rms_m']:.2f} mm (max {1000 * r['translation_max_m']:.2f}), "
          f"rotation rms {r['rotation_rms_deg']:.3f} deg (max {r['rotation_max_deg']:.3f})")
    if "frame2base_rms_mm" in report:
        print(f"  square touch: Frame-to-Faro rms {report['frame2base_rms_mm']:.2f} mm, "
              f"Frame-to-FOB rms {report['frame2transmitter_rms_mm']:.2f} mm")
    lc = report["loop_check"]
    print(f"  loop check (tolerance 3x rms = {lc['tolerance_mm']:.1f} mm / {lc['tolerance_deg']:.2f} deg): "
          f"{100 * lc['used_within_tolerance']:.0f} % of used poses close; over all quiet samples "
          f"{100 * lc['all_within_tolerance']:.0f} % (median {lc['all_median_mm']:.1f} mm, {lc['all_median_deg']:.2f} deg "
          f"— the distortion the table corrects)")
    if "recalibration" in report:
        print("  future-work option (even samples train, odd test): re-run the loop calibration on LUT-corrected "
              "readings, rebuild the table")
        for name, v in report["recalibration"].items():
            a = v["aux_errors"]
            print(f"    {name:13s} receiver2tip err {a['receiver2tip']['position_mm']:.2f} mm "
                  f"{a['receiver2tip']['angle_deg']:.2f} deg, base2transmitter err "
                  f"{a['base2transmitter']['position_mm']:.2f} mm {a['base2transmitter']['angle_deg']:.2f} deg; "
                  f"held-out error {v['uncorrected_position_mm_mean']:.2f} mm {v['uncorrected_orientation_deg_mean']:.2f} "
                  f"deg -> corrected {v['corrected_position_mm_mean']:.2f} mm "
                  f"{v['corrected_orientation_deg_mean']:.2f} deg ({v['test_samples']} samples)")


def configure(p) -> None:
    p.description = ("The paper's §3.5 loop: estimate the auxiliary transforms that close the "
                     "truth tracker's readings into the FOB's frame.")
    sub = p.add_subparsers(dest="loop_action", metavar="ACTION", required=True)
    c = sub.add_parser("calibrate", help="estimate the auxiliary transforms and print their errors",
                       description="Estimate receiver2tip and base2transmitter from paired samples (a journal from "
                                   "arreg collect, or a session simulated on --lab), using the samples nearest the "
                                   "transmitter; print each transform, its residuals and, on a simulated lab, its "
                                   "error against the simulator's truth.")
    c.add_argument("journal", nargs="?", metavar="JOURNAL", help="collection journal (arreg collect)")
    c.add_argument("--lab", help="simulated lab (for truth, square touches, or to simulate a session)")
    c.add_argument("--samples", type=count(1, MAX_SIMULATED_SAMPLES), default=2000,
                   help=f"samples to simulate without a journal, 1..{MAX_SIMULATED_SAMPLES} (default %(default)s)")
    c.add_argument("--seed", type=count(0), default=0,
                   help="seed of the simulated session / square touches (default %(default)s)")
    c.add_argument("--procedure", choices=PROCEDURES, default="hand-eye",
                   help="hand-eye: AX=YB (default); paper: square touches for Frame-to-Faro and Frame-to-FOB")
    c.add_argument("--count", type=count(MIN_POSES), default=200,
                   help=f"poses nearest the transmitter to use, >= {MIN_POSES} (default %(default)s)")
    c.add_argument("--max-distance", dest="max_distance", type=positive,
                   help="only poses within this range of the transmitter, m (default: no limit)")
    c.add_argument("--method", default="auto", choices=("shah", "li", "lsq", "auto"),
                   help="AX=YB solver (default %(default)s)")
    c.add_argument("--square", type=positive, default=0.6,
                   help="side of the touched square, m (paper procedure; default %(default)s)")
    c.add_argument("--recalibrate", action="store_true",
                   help="also re-run the calibration on LUT-corrected readings and report the effect")
    c.add_argument("-o", "--output", help="write the auxiliary transforms JSON (arreg collect --aux, arreg import)")
    c.add_argument("--json", action="store_true", help="print the report as JSON")
    c.set_defaults(func=run_calibrate)
