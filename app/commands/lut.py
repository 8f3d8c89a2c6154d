"""``arreg lut build|apply|evaluate|check|volume``: correction tables (the paper's LUT and the baselines).

The work is :mod:`arreg.app.correction`'s; this module parses, calls and prints.
"""
from __future__ import annotations

import json
import sys

from arreg.app.commands.arg_types import count, positive, real
from arreg.app.commands.outputs import output_file
from arreg.calib.correction import method_names
from arreg.calib.correction.error_frame import DEFAULT_ERROR_FRAME, ERROR_FRAMES
from arreg.calib.correction.table_options import CORNER_MODES, TableOptions
from arreg.calib.errors import InputError
from arreg.calib.noise_cutoffs import (MAX_NOISE_ORI, MAX_NOISE_POS_M, TRUTH_MAX_NOISE_ORI, TRUTH_MAX_NOISE_POS_M,
                                       NoiseCutoffs)

TABLE = TableOptions()

# The table's grid covers the samples' box (a few metres): below 1 cm spacing it holds tens of
# millions of points, each resampled from its neighbours, for a tracker whose noise cut-off is 20 mm.
MIN_RESOLUTION_M = 0.01
MAX_RESOLUTION_M = 1.0
MAX_MIN_SAMPLES = 10_000  # a typo's bound: most of the paper's 12801-sample session inside one kernel
MAX_DEGREE = 6  # arreg.calib.correction.polynomial.MAX_DEGREE, the highest its held-out choice tries


def configure(lut) -> None:
    lut.description = "Correction tables from calibration samples (paper §4.2-§4.4)."
    sub = lut.add_subparsers(dest="lut_command", metavar="ACTION", required=True)

    b = sub.add_parser("build", help="build a correction model from an interchange CSV",
                       description="Average each sample, reject noisy ones (paper §3.2) and fit the correction.")
    b.add_argument("samples", help="interchange CSV of calibration readings")
    b.add_argument("-o", "--output", required=True, help="model file to write (.npz)")
    b.add_argument("--method", default="lut", choices=[*method_names(), "auto"],
                   help="correction method (default lut, the paper's table). 'auto' cross-validates every method "
                        "and a few settings of each (5 spatially blocked folds of 0.2 m cubes), scoring each sample "
                        "by position error mm + 1 mm per degree of orientation error, and keeps lut (with the table "
                        "options given) unless another beats it by more than the best one's standard error; it "
                        "prints every candidate's score and stores them in the model's metadata ('auto'). "
                        "It fits 14 candidates 5 times: 2-4 minutes for 12801 samples on 2 cores")
    b.add_argument("--resolution", type=real(MIN_RESOLUTION_M, MAX_RESOLUTION_M), default=TABLE.resolution,
                   help=f"lut grid spacing, m ({MIN_RESOLUTION_M:g}..{MAX_RESOLUTION_M:g}; default %(default)s)")
    b.add_argument("--sigma", type=positive, default=TABLE.sigma, help="lut Gaussian sigma, m (default %(default)s)")
    b.add_argument("--cutoff", type=positive, default=TABLE.cutoff,
                   help="lut kernel cut-off radius, m (default %(default)s)")
    b.add_argument("--min-samples", type=count(1, MAX_MIN_SAMPLES), default=TABLE.min_samples,
                   help="lut: samples needed within the cut-off (default %(default)s)")
    b.add_argument("--min-weight", type=real(0.0), default=TABLE.min_weight,
                   help="lut: total Gaussian weight needed, a sum of per-sample weights each a fraction <= 1 "
                        "(default %(default)s)")
    b.add_argument("--corners", default=TABLE.corners, choices=CORNER_MODES,
                   help="lut: how corner rotations are combined (default slerp, the paper's)")
    b.add_argument("--degree", type=count(1, MAX_DEGREE), default=None,
                   help=f"polynomial degree, 1..{MAX_DEGREE} (default: chosen by held-out error; auto tries its own)")
    b.add_argument("--max-noise-pos", type=positive, default=MAX_NOISE_POS_M,
                   help="tracker position noise cut-off, m (default %(default)s)")
    b.add_argument("--max-noise-ori", type=positive, default=MAX_NOISE_ORI,
                   help="tracker orientation noise cut-off, the unit-vector metric: a ratio, 0.05 is about 2.9 deg "
                        "(default %(default)s)")
    b.add_argument("--truth-max-noise-pos", type=positive, default=TRUTH_MAX_NOISE_POS_M,
                   help="truth position noise cut-off, m (default %(default)s)")
    b.add_argument("--truth-max-noise-ori", type=positive, default=TRUTH_MAX_NOISE_ORI,
                   help="truth orientation noise cut-off, the unit-vector metric: a ratio, 0.018 is about 1.0 deg "
                        "(default %(default)s)")
    b.add_argument("--error-frame", choices=ERROR_FRAMES, default=DEFAULT_ERROR_FRAME,
                   help=f"side of the measured rotation the error is applied on (default {DEFAULT_ERROR_FRAME}, "
                        "which corrects better on held-out data)")
    b.add_argument("--json", action="store_true", help="print the model's metadata as JSON on stdout")
    b.add_argument("--quiet", "--no-progress", dest="quiet", action="store_true",
                   help="no progress display for the error bound's fits and --method auto (a bar on a terminal, plain lines in a log)")
    b.set_defaults(func=_build)

    a = sub.add_parser("apply", help="correct every tracker row of an interchange CSV",
                       description="Tracker rows are corrected; truth rows and sample ids pass through unchanged.")
    a.add_argument("model", help="model file from 'arreg lut build'")
    a.add_argument("input", help="interchange CSV")
    a.add_argument("-o", "--output", required=True, help="corrected interchange CSV")
    a.add_argument("--uncertainty", action="store_true",
                   help="add columns pos_err95_m (m) and ori_err95_rad (rad): the model's 95 %% error bound per "
                        "tracker row (empty on truth rows)")
    a.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    a.set_defaults(func=_apply)

    e = sub.add_parser("evaluate", help="before/after errors of a model on test samples",
                       description="Mean, median, p95 and max position (mm) and orientation (deg) error before and "
                                   "after correction, over the samples inside the model by default.")
    e.add_argument("model", help="model file")
    e.add_argument("samples", help="interchange CSV of test readings")
    e.add_argument("--all", action="store_true", help="include samples outside the calibrated volume")
    e.add_argument("--json", action="store_true", help="print the result as JSON on stdout")
    e.set_defaults(func=_evaluate)

    c = sub.add_parser("check", help="does the model still hold? drift check on >= 10 fresh paired readings",
                       description="Tests fresh paired readings (tracker and truth rows per sample, e.g. a short "
                                   "'arreg collect' or 'arreg sim collect' session) against the model's calibrated "
                                   "error bound: the mean normalised residual vector and the count of readings "
                                   "beyond their 95 % bound, at a false-alarm rate <= 5 %. Exit status: 0 valid, "
                                   "3 recalibrate, 2 bad input (fewer than 10 usable readings, a model without a "
                                   "bound). Readings outside the table or failing the noise cut-offs are counted "
                                   "and not used.")
    c.add_argument("model", help="model file from 'arreg lut build' (with an error bound)")
    c.add_argument("readings", help="interchange CSV of >= 10 fresh paired readings")
    c.add_argument("--json", action="store_true", help="print the result as JSON on stdout")
    c.set_defaults(func=_check)

    v = sub.add_parser("volume", help="the safe working volume: a model's 95 %% position bound as an NRRD volume",
                       description="The model's predicted 95 % bound on the corrected position error on a regular "
                                   "grid over its calibrated box, written as an NRRD volume 3D Slicer opens, and where "
                                   "it stays under 1, 2 and 5 mm. Frame: the transmitter's (x forward, y right, z down) "
                                   "in millimetres, written as NRRD space right-anterior-superior with the identity as "
                                   "directions, so a voxel at transmitter (x, y, z) mm sits at Slicer's RAS (x, y, z), "
                                   "where Slicer also puts the transforms 'arreg serve' streams. Values: the bound in "
                                   "mm (float32); voxels outside the calibrated data hold 1000.")
    v.add_argument("model", help="model file from 'arreg lut build' (with its error bound)")
    v.add_argument("-o", "--output", required=True, help="NRRD volume to write (.nrrd)")
    v.add_argument("--spacing-mm", type=positive, default=20.0,
                   help="voxel size, mm (default %(default)s; at most 8 million voxels over the model's box)")
    v.add_argument("--orientation", default="p95", metavar="SUMMARY",
                   help="receiver orientation the bound is taken at: p95 (default; per voxel, the 95th percentile "
                        "over the orientations the model was calibrated with), median, identity, or a quaternion "
                        "w,x,y,z (receiver2transmitter)")
    v.add_argument("--labels", default=None, metavar="PATH",
                   help="also write a label map (.nrrd, uint8): 0 outside the calibrated data, 1 bound < 1 mm, "
                        "2 < 2 mm, 3 < 5 mm, 4 above")
    v.add_argument("--json", action="store_true", help="print the regions as JSON on stdout")
    v.add_argument("--quiet", "--no-progress", dest="quiet", action="store_true", help="no progress display (a bar on a terminal, plain lines in a log)")
    v.set_defaults(func=_volume)


def _build(args) -> int:
    output_file(args.output)
    from arreg.app.correction.build_file import build_model_file

    table = TableOptions(args.resolution, args.sigma, args.cutoff, args.min_samples, args.min_weight, args.corners)
    cutoffs = NoiseCutoffs(args.max_noise_pos, args.max_noise_ori, args.truth_max_noise_pos, args.truth_max_noise_ori)
    built = build_model_file(args.samples, args.output, args.method, table=table, degree=args.degree,
                             error_frame=args.error_frame, cutoffs=cutoffs,
                             show_progress=not args.quiet)
    _warn(built.warnings)
    print(json.dumps(built.to_json(), indent=2, default=float) if args.json else built.line())
    return 0


def _warn(warnings) -> None:
    for warning in warnings:
        print(f"arreg: warning: {warning}", file=sys.stderr)


def _apply(args) -> int:
    output_file(args.output)
    from arreg.app.correction.apply_file import correct_csv

    corrected = correct_csv(args.model, args.input, args.output, uncertainty=args.uncertainty)
    _warn(corrected.warnings)
    print(json.dumps(corrected.to_json(), indent=2) if args.json else corrected.line())
    return 0


def _evaluate(args) -> int:
    from arreg.app.correction.evaluate_file import evaluate_csv

    evaluation = evaluate_csv(args.model, args.samples, include_outside=args.all)
    _warn(evaluation.warnings)
    print(json.dumps(evaluation.to_json(), indent=2) if args.json else "\n".join(evaluation.lines()))
    return 0


def _check(args) -> int:
    from arreg.app.correction.check_file import check_csv

    result = check_csv(args.model, args.readings)
    _warn(result.warnings)
    print(json.dumps(result.to_json(), indent=2) if args.json else "\n".join(result.lines()))
    return result.exit_code


def _volume(args) -> int:
    import os

    output_file(args.output)
    if args.labels is not None:
        output_file(args.labels)
        if os.path.abspath(args.labels) == os.path.abspath(args.output):
            raise InputError(args.output, None, "the volume and --labels must be different files")
    from arreg.app.correction.volume_file import write_volume_file
    from arreg.app.progress import progress

    with progress(disable=args.quiet) as bar:
        task = bar.add_task("volume", total=None, status="", unit="voxels")
        written = write_volume_file(args.model, args.output, args.spacing_mm, args.orientation, args.labels,
                                    on_chunk=lambda done, total: bar.update(task, completed=done, total=total))
    print(json.dumps(written.to_json(), indent=2) if args.json else "\n".join(written.lines()))
    return 0
