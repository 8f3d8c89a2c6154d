"""``arreg restricted``: tables from restricted (outside-looking-in) orientations vs general ones."""
from __future__ import annotations

import json
import sys

from arreg.app.commands.arg_types import count
from arreg.calib.errors import InputError
from arreg.tracking.resources import lab_path

# ~80x the paper's 12801 per profile: every sample is held in memory while the models are built
MAX_SAMPLES = 1_000_000


def configure(p) -> None:
    p.description = ("Build each correction method from a collection with the operator's general orientations "
                     "(human) and from one restricted to the head rig's views of the board (hmd, arreg sim collect "
                     "--orientations hmd); score every model on independent test samples of both profiles. "
                     "bias = angle of the mean receiver-frame orientation error, the floor of a head-to-camera "
                     "calibration's rotation error.")
    p.add_argument("--lab", default="unc-lab", help="lab name under assets/labs or a TOML path (default unc-lab)")
    p.add_argument("--train", type=count(10, MAX_SAMPLES), default=12801,
                   help=f"training samples per profile, 10-{MAX_SAMPLES} (default 12801)")
    p.add_argument("--test", type=count(1, MAX_SAMPLES), default=2000,
                   help=f"test samples per profile, 1-{MAX_SAMPLES} (default 2000)")
    p.add_argument("--seed", type=count(0), default=0, help="random seed, an integer >= 0 (default 0)")
    p.add_argument("--methods", default="lut,orientation-poly,orientation-lut",
                   help="methods, comma-separated (default %(default)s)")
    p.add_argument("--json", action="store_true", help="print the rows as JSON on stdout")
    p.add_argument("--quiet", "--no-progress", dest="quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def _lines(rows: list[dict]) -> list[str]:
    out = [f"{'train':<7}{'method':<18}{'test':<7}{'n':>6}{'pos mm':>9}{'ori deg':>9}{'bias deg':>10}"]
    for r in rows:
        out.append(f"{r['train']:<7}{r['method']:<18}{r['test']:<7}{r['evaluated']:>6}{r['position_mm']:9.2f}"
                   f"{r['orientation_deg']:9.3f}{r['orientation_bias_deg']:10.3f}")
    for t in dict.fromkeys(r["test"] for r in rows):
        r = next(x for x in rows if x["test"] == t)
        out.append(f"uncorrected on {t}: position {r['position_before_mm']:.2f} mm, orientation "
                   f"{r['orientation_before_deg']:.3f} deg, bias {r['orientation_bias_before_deg']:.3f} deg")
    return out


def run(args) -> int:
    from arreg.calib.correction import method_names

    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    unknown = [m for m in methods if m not in method_names()]
    if not methods or unknown:
        raise InputError(None, "--methods", f"unknown or no method {unknown}: expected some of {', '.join(method_names())}")
    path = lab_path(args.lab)
    if not path.exists():
        raise InputError(str(path), None, "no such lab file")
    from arreg.app.progress import progress
    from arreg.app.studies.restricted_orientations import restricted_tradeoff
    from arreg.tracking.sim.lab import Lab
    from arreg.tracking.sim.operator import ORIENTATION_PROFILES

    lab = Lab.from_toml(path)
    with progress(disable=args.quiet) as bar:
        task = bar.add_task("build", total=len(methods) * len(ORIENTATION_PROFILES), status="", unit="models")
        result = restricted_tradeoff(lab, args.train, args.test, args.seed, methods,
                                     on_step=lambda: bar.update(task, advance=1))
    if args.json:
        print(json.dumps(result.to_json(), indent=2))
    else:
        print(f"lab {result.lab}: {result.train_samples} training samples per profile; rows of one test profile "
              f"share its quiet test samples inside every model", file=sys.stderr)
        print("\n".join(_lines(result.rows)))
    return 0
