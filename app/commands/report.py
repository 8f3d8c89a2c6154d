"""``arreg report RUN_DIR``: the self-contained HTML report and metrics.json of a run."""
from __future__ import annotations

import json
import sys


def run_report(args) -> int:
    from arreg.app.report.build import build_report
    from arreg.app.report.metrics import get

    report = build_report(args.run_dir, show_progress=not args.no_progress)
    m = report.metrics
    if args.json:
        print(json.dumps({"report": str(report.html_path), "metrics": str(report.metrics_path),
                          "targets": m["targets"], "missing": m["missing"]}, indent=2, default=str))
        return 0
    out = sys.stdout
    for label, key in (("position mm, independent, before/after (mean)", "calibration.position_mm"),
                       ("orientation deg, independent, before/after (mean)", "calibration.orientation_deg")):
        node = get(m, key)
        if node:
            print(f"{label}: {node['before']['mean']:.2f} -> {node['after']['mean']:.2f}", file=out)
    for name, v in m.get("registration", {}).items():
        px = v.get("pixels", {})
        median = px.get("median")
        print(f"registration {name:<24} median " + ("—" if median is None else f"{median:8.2f} px"), file=out)
    faults = get(m, "pipeline.faults")
    if faults:
        kinds = ", ".join(f"{k} {n}" for k, n in faults["frames_flagged"].items() if n)
        print(f"pipeline faults: {faults['frames_in']} frames in, {faults['frames_clean']} clean"
              + (f"; flagged: {kinds}" if kinds else ""), file=out)
    for name, t in m["targets"].items():
        value = f"{t['value']:.2f}" if isinstance(t["value"], float) else t["value"]
        print(f"target {name}: {value} (wanted {t['target']}) {'met' if t['met'] else 'NOT met'}", file=out)
    for name, reason in m["missing"].items():
        print(f"missing {name}: {reason}", file=out)
    print(f"report: {report.html_path}\nmetrics: {report.metrics_path}", file=out)
    return 0


def configure(parser) -> None:
    p = parser
    p.description = ("Read a run directory (the layout `arreg demo` writes: collection/, loop/, correction/, "
                    "evaluation/, camera/, pipeline/), recompute every metric from its files, and write "
                    "RUN_DIR/report.html (self-contained, plots embedded) and RUN_DIR/metrics.json. A step "
                    "that has not run gives a section saying so; a corrupt file is an error.")
    p.add_argument("run_dir", metavar="RUN_DIR", help="the run directory")
    p.add_argument("--json", action="store_true", help="print the paths, targets and missing sections as JSON")
    p.add_argument("--no-progress", dest="no_progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run_report)
