"""``arreg demo``: collect, calibrate, correct, evaluate, run the see-through pipeline, report."""
from __future__ import annotations

import json
import sys


def run_demo_command(args) -> int:
    from arreg.app.demo import DemoConfig, run_demo
    from arreg.app.demo.summary import print_summary

    changes = {k: v for k, v in (("out", args.out), ("samples", args.samples), ("frames", args.frames),
                                 ("seed", args.seed), ("workers", args.workers),
                                 ("fixture", args.fixture)) if v is not None}
    cfg = DemoConfig.quick_config(**changes) if args.quick else DemoConfig(**changes)
    result = run_demo(cfg, show_progress=not args.no_progress, log=lambda msg: print(msg, file=sys.stderr))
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
    p.add_argument("--out", help="run directory (default runs/demo)")
    p.add_argument("--samples", type=int, help="collection samples (12801; quick 1500)")
    p.add_argument("--frames", type=int, help="pipeline frames (300; quick 12)")
    p.add_argument("--seed", type=int, help="base seed of every step (1)")
    p.add_argument("--workers", type=int, help="processes for independent steps (2)")
    p.add_argument("--fixture", metavar="TOML",
                   help="the board the camera is calibrated on and the pipeline sees (default assets/fixtures/board.toml)")
    p.add_argument("--quick", action="store_true", help="small numbers everywhere, for a first look or a test")
    p.add_argument("--json", action="store_true", help="print paths, times and targets as JSON")
    p.add_argument("--no-progress", dest="no_progress", action="store_true", help="no progress bars")
    p.set_defaults(func=run_demo_command)
