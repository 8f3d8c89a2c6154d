"""``arreg report RUN_DIR``: the self-contained HTML report and metrics.json of a run.

The work is :func:`arreg.app.report.build.build_report`'s; this module parses, checks where it
will write, calls and prints.
"""
from __future__ import annotations

import json
from pathlib import Path


def _run_folder(path: str) -> Path:
    """``RUN_DIR`` when it is an existing folder the report and metrics.json may be written into."""
    from arreg.app.commands.outputs import output_file, output_folder
    from arreg.calib.errors import InputError

    folder = Path(path)
    if not folder.exists():
        raise InputError(folder, None, "no such run folder")
    if not folder.is_dir():
        raise InputError(folder, None, "is a file; a run folder (the one 'arreg demo --out' wrote) is wanted here")
    output_folder(folder)
    output_folder(folder / "figures")  # the figures are also kept as files beside the report
    for name in ("report.html", "metrics.json"):
        output_file(folder / name)
    return folder


def run_report(args) -> int:
    run_dir = _run_folder(args.run_dir)  # before any metric is computed or figure drawn
    from arreg.app.report.build import build_report

    report = build_report(run_dir, show_progress=not args.quiet)
    print(json.dumps(report.to_json(), indent=2, default=str) if args.json else "\n".join(report.lines()))
    return 0


def configure(p) -> None:
    p.description = ("Read a run directory (the layout `arreg demo` writes: collection/, loop/, correction/, "
                     "evaluation/, camera/, pipeline/), recompute every metric from its files, and write "
                     "RUN_DIR/report.html (self-contained, plots embedded) and RUN_DIR/metrics.json. A step "
                     "that has not run gives a section saying so; a corrupt file is an error.")
    p.add_argument("run_dir", metavar="RUN_DIR", help="the run directory")
    p.add_argument("--json", action="store_true", help="print the paths, targets and missing sections as JSON")
    p.add_argument("--quiet", "--no-progress", dest="quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run_report)
