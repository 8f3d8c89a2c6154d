"""``arreg demo``: collect, calibrate, correct, evaluate, run the see-through pipeline, report."""
from __future__ import annotations

import json
import sys

from arreg.app.commands.arg_types import count

# ~80x the paper's 12801: every sample is held in memory by the calibration and table steps
MAX_SAMPLES = 1_000_000
MAX_FRAMES = 108_000  # one hour at 30 fps, as `arreg run` (its rows are kept for the summary)
MAX_WORKERS = 64


def run_demo_command(args) -> int:
    from arreg.app.commands.outputs import made_folder, output_folder
    from arreg.app.demo import DemoConfig, run_demo
    from arreg.app.demo.summary import print_summary

    out = output_folder(args.out or DemoConfig.out)  # before anything is collected

    changes = {k: v for k, v in (("out", args.out), ("samples", args.samples), ("frames", args.frames),
                                 ("seed", args.seed), ("workers", args.workers),
                                 ("fixture", args.fixture)) if v is not None}
    cfg = DemoConfig.quick_config(**changes) if args.quick else DemoConfig(**changes)
    with made_folder(out):  # a demo that fails before writing anything leaves no empty folder
        result = run_demo(cfg, show_progress=not args.quiet, log=lambda msg: print(msg, file=sys.stderr))
    if args.json:
        print(json.dumps(result.to_json(), indent=2, default=str))
    else:
        print_summary(result)
    return 0


def configure(p) -> None:
    p.description = ("Collect samples through the FOB protocol with the simulated Faro arm, calibrate the "
                     "transformation loop, build the LUT and the baselines, evaluate on independent test sets and "
                     "outdoors, calibrate the camera, run the see-through pipeline, and write the report and "
                     "recordings into --out (layout: see app/demo/__init__.py). Re-running on the same --out resumes the "
                     "collection journal.")
    p.add_argument("--out", metavar="DIR", help="run directory (default runs/demo)")
    p.add_argument("--samples", type=count(10, MAX_SAMPLES),
                   help=f"collection samples, 10-{MAX_SAMPLES} (default 12801; with --quick 1500)")
    p.add_argument("--frames", type=count(1, MAX_FRAMES),
                   help=f"pipeline frames, 1-{MAX_FRAMES} (default 300; with --quick 12)")
    p.add_argument("--seed", type=count(0), help="base seed of every step, an integer >= 0 (default 1)")
    p.add_argument("--workers", type=count(1, MAX_WORKERS),
                   help=f"processes for independent steps, 1-{MAX_WORKERS} (default 2)")
    p.add_argument("--fixture", metavar="TOML",
                   help="the board the camera is calibrated on and the pipeline sees (default assets/fixtures/board.toml)")
    p.add_argument("--quick", action="store_true", help="small numbers everywhere, for a first look or a test")
    p.add_argument("--json", action="store_true", help="print paths, times and targets as JSON")
    p.add_argument("--quiet", "--no-progress", dest="quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=run_demo_command)
