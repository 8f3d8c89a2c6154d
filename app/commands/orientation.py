"""``arreg orientation study|compare|budget``: orientation-dependent error on the simulated lab.

Each action parses, calls one function of :mod:`arreg.app.studies.orientation_results` and
prints its table (or, with ``--json``, its JSON form).
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import argparse

from arreg.app.commands.arg_types import count, real
from arreg.calib.errors import InputError
from arreg.tracking.resources import lab_path

NEW_METHODS = ["orientation-lut", "orientation-poly", "physics"]
DEFAULT_BUDGETS = "1000,2000,4000,8000,12801,25000"
# ~80x the paper's 12801: every sample (and, for a budget, every model) is held in memory
MAX_SAMPLES = 1_000_000
MAX_PER_AXIS = 10  # 1 + 10**3 positions, each a full orientation sweep
SPLIT_CHOICES = ("random", "orientation")  # arreg.app.studies.orientation_results.SPLITS, without numpy
DEFAULT_TRAIN_REGION = "level:70"  # orientation_results.DEFAULT_TRAIN_REGION (tests pin they agree)
SPLIT_HELP = ("random: training and test sessions draw the operator's orientations alike; orientation: train "
              "within --train-region, test only at least 40 deg beyond it (every test orientation >= 40 deg from "
              "every training one)")


def _rolls(text: str) -> list[float]:
    """``--rolls``: comma-separated roll angles, deg, each within +-180."""
    angle = real(-180.0, 180.0)
    try:
        values = [angle(v) for v in text.split(",") if v.strip()]
    except argparse.ArgumentTypeError as exc:
        raise argparse.ArgumentTypeError(f"expected comma-separated angles in deg: {exc}") from None
    if not values:
        raise argparse.ArgumentTypeError("expected at least one angle")
    return values


def _budgets(text: str) -> list[int]:
    """``--budgets``: comma-separated sample counts, each 10..MAX_SAMPLES; sorted, without repeats."""
    budget = count(10, MAX_SAMPLES)
    try:
        values = sorted({budget(v) for v in text.split(",") if v.strip()})
    except argparse.ArgumentTypeError as exc:
        raise argparse.ArgumentTypeError(f"expected comma-separated sample counts: {exc}") from None
    if not values:
        raise argparse.ArgumentTypeError("expected at least one sample count")
    return values


def configure(top) -> None:
    top.description = ("The paper's §4.7 open problem on the simulated lab: how error depends "
                       "on the receiver's orientation, and orientation-aware corrections.")
    sub = top.add_subparsers(dest="orientation_command", metavar="ACTION", required=True)

    s = sub.add_parser("study", help="§4.7 fixed-position sweeps at several positions",
                       description="At each position (the volume's centre and a grid at its quartiles) measure "
                                   "orientation and position error over azimuth x elevation x roll, and how much of "
                                   "what a position-only correction leaves a model of orientation explains "
                                   "(2-fold cross-validated).")
    _common(s)
    s.add_argument("--per-axis", type=count(1, MAX_PER_AXIS), default=2,
                   help=f"grid positions per axis besides the centre, 1-{MAX_PER_AXIS} (default 2)")
    s.add_argument("--az-step", type=real(1.0, 360.0), default=20.0, help="azimuth step, 1-360 deg (default 20)")
    s.add_argument("--el-step", type=real(1.0, 120.0), default=20.0,
                   help="elevation step, 1-120 deg (default 20; elevations up to ±60)")
    s.add_argument("--rolls", type=_rolls, default="-40,0,40",
                   help="roll angles, deg, comma-separated; write --rolls=-40,0 when the first is negative "
                        "(default -40,0,40)")
    s.add_argument("--out", metavar="DIR", help="folder for study.json and PNG plots (default: none written)")
    s.set_defaults(func=_study)

    c = sub.add_parser("compare", help="every method on independent test data, against the 3D table and no correction",
                       description="Build lut and the orientation-aware methods on --train samples from --lab; "
                                   "score them on --test independent samples from --test-lab (default: --lab), on "
                                   "a random split, an orientation split or both side by side. Errors are mean "
                                   "position (mm) and orientation (deg) after correction; 'x lut' is the ratio to "
                                   "the 3D table's on the same test samples, 'x raw' to no correction.")
    _common(c)
    c.add_argument("--train", type=count(10, MAX_SAMPLES), default=12801,
                   help=f"training samples, 10-{MAX_SAMPLES} (default 12801, the paper's)")
    c.add_argument("--test", type=count(1, MAX_SAMPLES), default=3000,
                   help=f"test samples, 1-{MAX_SAMPLES} (default 3000)")
    c.add_argument("--test-lab", help="lab for the test samples, e.g. unc-lab-receiver-b (default: --lab)")
    c.add_argument("--methods", default=",".join(NEW_METHODS),
                   help="methods besides lut, comma-separated (default %(default)s)")
    c.add_argument("--split", choices=("random", "orientation", "both"), default="both",
                   help=SPLIT_HELP + "; both: one then the other (default both)")
    _train_region(c)
    _source(c)
    c.set_defaults(func=_compare)

    b = sub.add_parser("budget", help="error after correction vs number of collection samples",
                       description="Each method built on the first N samples of one session, for each N in "
                                   "--budgets, scored on independent test samples; compared with the paper's "
                                   "26x estimate for a 6D table.")
    _common(b)
    b.add_argument("--budgets", type=_budgets, default=DEFAULT_BUDGETS,
                   help=f"sample counts, comma-separated, each 10-{MAX_SAMPLES} (default {DEFAULT_BUDGETS})")
    b.add_argument("--test", type=count(1, MAX_SAMPLES), default=3000,
                   help=f"test samples, 1-{MAX_SAMPLES} (default 3000)")
    b.add_argument("--methods", default="lut," + ",".join(NEW_METHODS),
                   help="methods, comma-separated (default %(default)s)")
    b.add_argument("--out", metavar="DIR", help="folder for budget.json and sample_budget.png (default: none written)")
    b.add_argument("--quiet", "--no-progress", dest="quiet", action="store_true", help="no progress bar")
    b.add_argument("--split", choices=SPLIT_CHOICES, default="random", help=SPLIT_HELP + " (default random)")
    _train_region(b)
    _source(b)
    b.set_defaults(func=_budget)


def _common(p) -> None:
    p.add_argument("--lab", default="unc-lab", help="lab name under assets/labs or a TOML path (default unc-lab)")
    p.add_argument("--seed", type=count(0), default=0, help="random seed, an integer >= 0 (default 0)")
    p.add_argument("--json", action="store_true", help="print the results as JSON on stdout")


def _source(p) -> None:
    p.add_argument("--source", choices=("operator", "still"), default="operator",
                   help="operator: the simulated operator's collection sessions (default); still: still samples "
                        "uniform in the lab's volume")


def _region(text: str) -> str:
    """``--train-region``: an inside region ``CENTER:RADIUS_DEG`` (checked, kept as text)."""
    from arreg.tracking.sim.orientation_region import OrientationRegion

    try:
        region = OrientationRegion.parse(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    if region.outside:
        raise argparse.ArgumentTypeError(f"the training region is a ball CENTER:RADIUS_DEG, not a complement: {text!r}")
    if region.radius_deg + 40.0 >= 180.0:
        raise argparse.ArgumentTypeError(f"radius must be below 140 deg (the test side starts 40 deg beyond it), "
                                         f"got {region.radius_deg:g}")
    return text


def _train_region(p) -> None:
    p.add_argument("--train-region", type=_region, default=DEFAULT_TRAIN_REGION, metavar="CENTER:RADIUS_DEG",
                   help="orientation split's training orientations: within RADIUS_DEG deg (geodesic) of CENTER, "
                        "roll,pitch,yaw deg or 'level' (the receiver's axes along the transmitter's); tests at "
                        "RADIUS_DEG + 40 deg or more (default %(default)s)")


def _load_lab(name: str):
    from arreg.tracking.sim.lab import Lab
    path = lab_path(name)
    if not path.exists():
        raise InputError(str(path), None, "no such lab file")
    return Lab.from_toml(path)


def _methods(text: str) -> list[str]:
    from arreg.calib.correction import method_names
    names = [m.strip() for m in text.split(",") if m.strip()]
    unknown = [m for m in names if m not in method_names()]
    if unknown or not names:
        raise InputError(None, "--methods", f"unknown method(s) {unknown} (known: {', '.join(method_names())})")
    return names


def _out_dir(path: str | None, files: tuple[str, ...]) -> Path | None:
    """``--out`` checked before any work: a folder we may write (made when the study is done) and
    no folder where one of its ``files`` goes."""
    if path is None:
        return None
    from arreg.app.commands.outputs import output_file, output_folder

    out = output_folder(path)
    if out.is_dir():  # a new folder holds nothing in the way
        for name in files:
            output_file(out / name)
    return out


def _save(result, out: Path) -> list[Path]:
    from arreg.app.commands.outputs import made_folder

    with made_folder(out):  # a save that fails leaves no empty folder behind
        return result.save(out)


def _emit(args, data, table_lines: list[str]) -> None:
    if args.json:
        print(json.dumps(data, indent=2))
    else:
        print("\n".join(table_lines))


def _study(args) -> int:
    out = _out_dir(args.out, ("study.json",))
    lab = _load_lab(args.lab)
    from arreg.app.studies.orientation_results import sweep_positions

    result = sweep_positions(lab, args.per_axis, args.az_step, args.el_step, args.rolls, seed=args.seed)
    lines = [f"{lab.name} (receiver {lab.receiver_serial}): {result.orientations} orientations at each position",
             f"{'position (m)':>22} {'ori err':>8} {'3D left':>8} {'expl.':>6} {'left':>6}"
             f" | {'pos err':>8} {'3D left':>8} {'expl.':>6} {'left':>6}",
             f"{'':>22} {'deg':>8} {'deg':>8} {'%':>6} {'deg':>6} | {'mm':>8} {'mm':>8} {'%':>6} {'mm':>6}"]
    for r in (s.stats for s in result.studies):
        p = "[" + ", ".join(f"{v:5.2f}" for v in r["position_m"]) + "]"
        lines.append(f"{p:>22} {r['orientation_error_deg']['mean']:8.2f} {r['orientation_left_by_3d_deg']:8.2f}"
                     f" {100 * r['orientation_explained_by_orientation']:6.1f}"
                     f" {r['orientation_left_by_orientation_model_deg']:6.2f}"
                     f" | {r['position_error_mm']['mean']:8.2f} {r['position_left_by_3d_mm']:8.2f}"
                     f" {100 * r['position_explained_by_orientation']:6.1f} {r['position_left_by_orientation_model_mm']:6.2f}")
    lines.append("3D left: RMS about the mean over orientations (what a position-only correction must leave); "
                 "expl.: share of it a model of orientation explains (held-out); left: what that model leaves.")
    if out is not None:
        written = _save(result, out)
        lines.append(f"wrote {written[0]} and {len(written) - 1} plots in {out}")
    _emit(args, result.to_json(), lines)
    return 0


def _compare_lines(rows: list[dict]) -> list[str]:
    lines = [f"{'method':<18}{'n':>6}{'pos mm':>9}{'x lut':>7}{'x raw':>7}{'ori deg':>9}{'x lut':>7}{'x raw':>7}"
             f"{'worse pos':>10}{'worse ori':>10}"]
    for r in rows:
        lines.append(f"{r['method']:<18}{r['evaluated']:>6}{r['position_mm']:9.2f}{r['position_vs_reference']:7.2f}"
                     f"{r['position_vs_uncorrected']:7.2f}{r['orientation_deg']:9.3f}{r['orientation_vs_reference']:7.2f}"
                     f"{r['orientation_vs_uncorrected']:7.2f}{r['worse_position']:>10}{r['worse_orientation']:>10}")
    r0 = rows[0]
    lines.append(f"uncorrected: position {r0['position_before_mm']:.2f} mm, orientation {r0['orientation_before_deg']:.3f} deg")
    return lines


def _split_title(c) -> str:
    """One comparison's heading: its split and, for the orientation split, the two regions."""
    if c.split == "random":
        return "random split: training and test orientations drawn alike"
    train, test = c.regions["train_region"], c.regions["test_region"]
    return (f"orientation split: trained within {train['radius_deg']:g} deg of {train['region'].split(':')[0]}, "
            f"tested at {test['radius_deg']:g} deg or more (every test orientation >= "
            f"{test['radius_deg'] - train['radius_deg']:g} deg from every training one)")


def _compare(args) -> int:
    methods = _methods(args.methods)
    lab = _load_lab(args.lab)
    test_lab = _load_lab(args.test_lab) if args.test_lab else lab
    from arreg.app.studies.orientation_results import compare_splits

    splits = SPLIT_CHOICES if args.split == "both" else (args.split,)
    result = compare_splits(lab, test_lab, args.train, args.test, methods, args.seed, args.source, splits,
                            args.train_region)
    first = result.comparisons[0]
    if first.receiver_mismatch:
        print(f"arreg: warning: test receiver {first.test_receiver} but the models were built for "
              f"{first.train_receiver}", file=sys.stderr)
    lines = []
    for c in result.comparisons:
        rows = c.rows
        lines += ["" if lines else None, _split_title(c),
                  f"trained on {args.train} {args.source} samples from {lab.name} ({lab.receiver_serial}), tested on "
                  f"{rows[0]['evaluated']} quiet samples from {test_lab.name} ({test_lab.receiver_serial}) inside the "
                  "lut table", *_compare_lines(rows)]
    _emit(args, result.to_json(), [line for line in lines if line is not None])
    return 0


def _budget(args) -> int:
    budgets = args.budgets
    methods = _methods(args.methods)
    out = _out_dir(args.out, ("budget.json", "sample_budget.png"))
    lab = _load_lab(args.lab)
    from arreg.app.progress import progress
    from arreg.app.studies.orientation_dependence import PAPER_6D_FACTOR, PAPER_SAMPLES
    from arreg.app.studies.orientation_results import sample_budget

    with progress(disable=args.quiet) as bar:
        task = bar.add_task("budget", total=len(budgets) * len(methods), status="", unit="models")
        result = sample_budget(lab, budgets, args.test, methods, args.seed, args.source,
                               on_step=lambda: bar.advance(task), split=args.split, train_region=args.train_region)
    lines = [f"{args.split} split" + ("" if args.split == "random" else
                                      f": trained within {args.train_region}, tested at >= 40 deg beyond it"),
             f"{'samples':>8} {'method':<18}{'pos mm':>9}{'ori deg':>9}{'worse pos':>10}{'worse ori':>10}"
             + (f" | on the samples inside it and lut at {result.reference['samples']}: n, pos mm, ori deg, lut pos mm,"
                " lut ori deg" if result.reference else "")]
    for r in result.rows:
        same = (f" | {r['same_samples_evaluated']:>5}{r['same_position_mm']:8.2f}{r['same_orientation_deg']:8.3f}"
                f"{r['reference_position_mm']:8.2f}{r['reference_orientation_deg']:8.3f}"
                if "reference_position_mm" in r else "")
        lines.append(f"{r['samples']:>8} {r['method']:<18}{r['position_mm']:9.2f}{r['orientation_deg']:9.3f}"
                     f"{r['worse_position']:>10}{r['worse_orientation']:>10}{same}")
    ref = result.reference
    if ref:
        lines.append(f"paper's 6D-table estimate: {PAPER_6D_FACTOR} x {PAPER_SAMPLES} = "
                     f"{PAPER_6D_FACTOR * PAPER_SAMPLES} samples; samples each method needs to match lut's "
                     f"{ref['orientation_deg']:.3f} deg at {ref['samples']}: "
                     + ", ".join(f"{m} {n if n is not None else '>' + str(budgets[-1])}"
                                 for m, n in result.samples_to_match.items()))
        lines.append(f"samples each method needs to be at most lut's error at {ref['samples']} in both position and "
                     "orientation on the same test samples: "
                     + ", ".join(f"{m} {n if n is not None else '>' + str(budgets[-1])}"
                                 for m, n in result.samples_to_beat.items()))
    if out is not None:
        written = _save(result, out)
        lines.append(f"wrote {written[0]} and {written[1]}")
    _emit(args, result.to_json(), lines)
    return 0
