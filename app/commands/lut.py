"""``arreg lut build|apply|evaluate``: correction tables (the paper's LUT and the baselines)."""
from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from arreg.calib.correction import build_model, load_model, method_names, save_model
from arreg.calib.correction.base import DEFAULT_ERROR_FRAME
from arreg.calib.correction.error_frame import ERROR_FRAMES
from arreg.calib.correction.evaluate import evaluate
from arreg.calib.correction.provenance import provenance_of
from arreg.calib.errors import InputError
from arreg.calib.readings_csv import Readings, read_readings, write_readings
from arreg.calib.samples import summarize_samples


def configure(parser) -> None:
    lut = parser
    lut.description = "Correction tables from calibration samples (paper §4.2-§4.4)."
    sub = lut.add_subparsers(dest="lut_command", metavar="ACTION", required=True)

    b = sub.add_parser("build", help="build a correction model from an interchange CSV",
                       description="Average each sample, reject noisy ones (paper §3.2) and fit the correction.")
    b.add_argument("samples", help="interchange CSV of calibration readings")
    b.add_argument("-o", "--output", required=True, help="model file to write (.npz)")
    b.add_argument("--method", default="lut", choices=method_names(), help="correction method (default lut, the paper's table)")
    b.add_argument("--resolution", type=float, default=0.05, help="lut grid spacing, m (default 0.05)")
    b.add_argument("--sigma", type=float, default=0.05, help="lut Gaussian sigma, m (default 0.05)")
    b.add_argument("--cutoff", type=float, default=0.15, help="lut kernel cut-off radius, m (default 0.15)")
    b.add_argument("--min-samples", type=int, default=2, help="lut: samples needed within the cut-off (default 2)")
    b.add_argument("--min-weight", type=float, default=0.01, help="lut: total Gaussian weight needed (default 0.01)")
    b.add_argument("--corners", default="slerp", choices=("slerp", "svd", "gaussian"),
                   help="lut: how corner rotations are combined (default slerp, the paper's)")
    b.add_argument("--degree", type=int, default=None, help="polynomial degree (default: chosen by held-out error)")
    b.add_argument("--max-noise-pos", type=float, default=0.020, help="tracker position noise cut-off, m")
    b.add_argument("--max-noise-ori", type=float, default=0.05, help="tracker orientation noise cut-off")
    b.add_argument("--truth-max-noise-pos", type=float, default=0.0075, help="truth position noise cut-off, m")
    b.add_argument("--truth-max-noise-ori", type=float, default=0.018, help="truth orientation noise cut-off")
    b.add_argument("--error-frame", choices=ERROR_FRAMES, default=DEFAULT_ERROR_FRAME,
                   help=f"side of the measured rotation the error is applied on (default {DEFAULT_ERROR_FRAME}, "
                        "which corrects better on held-out data)")
    b.add_argument("--json", action="store_true", help="print the model's metadata as JSON on stdout")
    b.set_defaults(func=_build)

    a = sub.add_parser("apply", help="correct every tracker row of an interchange CSV",
                       description="Tracker rows are corrected; truth rows and sample ids pass through unchanged.")
    a.add_argument("model", help="model file from 'arreg lut build'")
    a.add_argument("input", help="interchange CSV")
    a.add_argument("-o", "--output", required=True, help="corrected interchange CSV")
    a.set_defaults(func=_apply)

    e = sub.add_parser("evaluate", help="before/after errors of a model on test samples",
                       description="Mean, median, p95 and max position (mm) and orientation (deg) error before and "
                                   "after correction, over the samples inside the model by default.")
    e.add_argument("model", help="model file")
    e.add_argument("samples", help="interchange CSV of test readings")
    e.add_argument("--all", action="store_true", help="include samples outside the calibrated volume")
    e.add_argument("--json", action="store_true", help="print the result as JSON on stdout")
    e.set_defaults(func=_evaluate)


def _method_params(args) -> dict:
    table = {"resolution": args.resolution, "sigma": args.sigma, "cutoff": args.cutoff,
             "min_samples": args.min_samples, "min_weight": args.min_weight, "corners": args.corners}
    if args.method == "lut":
        return table
    if args.method == "polynomial":
        return {"degree": args.degree}
    if args.method.startswith("orientation-"):
        # orientation-aware methods sit on a 3D table whose options they take prefixed with lut_
        extra = {"degree": args.degree} if args.method == "orientation-poly" and args.degree is not None else {}
        return {**{f"lut_{k}": v for k, v in table.items()}, **extra}
    return {}


def _build(args) -> int:
    readings = read_readings(args.samples)
    samples = summarize_samples(readings, args.samples)
    try:
        model = build_model(args.method, samples, error_frame=args.error_frame, max_noise_pos=args.max_noise_pos,
                            max_noise_ori=args.max_noise_ori, truth_max_noise_pos=args.truth_max_noise_pos,
                            truth_max_noise_ori=args.truth_max_noise_ori,
                            provenance=provenance_of(args.samples, readings), **_method_params(args))
    except ValueError as exc:
        raise InputError(args.samples, None, str(exc)) from None
    save_model(model, args.output)
    m = model.metadata
    if args.json:
        print(json.dumps(m, indent=2, default=float))
    else:
        grid = m.get("grid")
        extra = f", grid {grid['shape']} with {grid['valid_points']} of {grid['points']} points computed" if grid else ""
        print(f"{args.output}: {model.method} from {m['samples_used']} samples "
              f"({m['samples_rejected']} rejected as noisy){extra}", file=sys.stderr if args.json else sys.stdout)
    return 0


def _apply(args) -> int:
    model = load_model(args.model)
    readings = read_readings(args.input)
    _warn_serial(model, readings, args.input)
    tracker = readings.source == "tracker"
    pos, quat = readings.position_m.copy(), readings.quat_wxyz.copy()
    if tracker.any():
        pos[tracker], quat[tracker] = model.correct(pos[tracker], quat[tracker])
    out = Readings(readings.sample, readings.source, pos, quat, readings.comments)
    comments = readings.comments + [f"corrected_by: {model.method} ({args.model})"]
    write_readings(args.output, out, comments)
    print(f"{args.output}: corrected {int(tracker.sum())} tracker rows, {int((~tracker).sum())} truth rows unchanged")
    return 0


def _warn_serial(model, readings: Readings, path: str) -> None:
    from arreg.calib.readings_csv import comment_fields
    ours = model.metadata.get("receiver_serial", "unknown")
    theirs = comment_fields(readings.comments).get("receiver_serial", "unknown")
    if "unknown" not in (ours, theirs) and ours != theirs:
        print(f"arreg: warning: {path}: receiver_serial {theirs} but the model was built for {ours}", file=sys.stderr)


def _evaluate(args) -> int:
    model = load_model(args.model)
    readings = read_readings(args.samples)
    _warn_serial(model, readings, args.samples)
    result = evaluate(model, summarize_samples(readings, args.samples), include_outside=args.all)
    if args.json:
        print(json.dumps(result, indent=2))
        return 0
    print(f"{model.method} ({model.error_frame} error frame) on {args.samples}: {result['evaluated']} samples "
          f"evaluated ({result['inside']} inside, {result['outside']} outside)")
    print(f"{'':16}{'mean':>9}{'median':>9}{'p95':>9}{'max':>9}")
    for q, unit in (("position_mm", "mm"), ("orientation_deg", "deg")):
        for when in ("before", "after"):
            s = result[q][when]
            print(f"{q.split('_')[0][:3]} {unit:>3} {when:<7}" + "".join(f"{s[k]:9.2f}" for k in ("mean", "median", "p95", "max")))
    w = result["worse"]
    print(f"made worse: position {w['position']}, orientation {w['orientation']}, both {w['both']}")
    return 0
