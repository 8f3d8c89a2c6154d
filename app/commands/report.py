"""``arreg report RUN_DIR``: the self-contained HTML report and metrics.json of a run.

The work is :func:`arreg.app.report.build.build_report`'s; this module parses, calls and prints.
"""
from __future__ import annotations

import json


def run_report(args) -> int:
    from arreg.app.report.build import build_report

    report = build_report(args.run_dir, show_progress=not args.no_progress)
    print(json.dumps(report.to_json(), indent=2, default=str) if args.json else "\n".join(report.lines()))
    return 0


def configure(p) -> None:
    p.description = ("Read a run directory (the layout `arreg demo` writes: collection/, loop/, correction/, "
                     "evaluation/, camera/, pipeline/), recompute every metric from its files, and write "
                     "RUN_DIR/report.html (self-contained, plots embedded) and RUN_DIR/metrics.json. A step "
                     "that has not run gives a section saying so; a corrupt file is an error.")
    p.add_argument("run_dir", metavar="RUN_DIR", help="the run directory")
    p.add_argument("--json", action="store_true", help="print the paths, targets and missing sections as JSON")
    p.add_argument("--no-progress", dest="no_progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run_report)
