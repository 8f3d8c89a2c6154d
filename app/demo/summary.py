"""The demo's summary table: our numbers beside the paper's, the targets, each step's time."""
from __future__ import annotations

import sys


def _row(label: str, ours, paper, unit: str = "") -> str:
    def f(v):
        return "—" if v is None else (f"{v:.2f}" if isinstance(v, float) else str(v))
    return f"  {label:<46}{f(ours):>10} {unit:<4}{f(paper):>10}"


def print_summary(result, out=None) -> None:
    """The demo's own summary table: our numbers beside the paper's, targets, per-step times."""
    from arreg.app.report.metrics import get

    out = sys.stdout if out is None else out  # looked up per call: a default bound at import outlives the stream

    m = result.metrics
    print(f"\n{'':48}{'ours':>10}      {'paper':>10}", file=out)
    for label, key, paper, unit in (
            ("position error before (mean, independent)", "calibration.position_mm.before.mean", 28.7, "mm"),
            ("position error after LUT", "calibration.position_mm.after.mean", 6.1, "mm"),
            ("orientation error before", "calibration.orientation_deg.before.mean", 3.5, "deg"),
            ("orientation error after LUT", "calibration.orientation_deg.after.mean", 2.1, "deg"),
            ("position error removed", "calibration.reduction_percent.position", 78.6, "%"),
            ("orientation error removed", "calibration.reduction_percent.orientation", 40.1, "%"),
            ("outdoors, uncorrected, < 1 m", "outdoors.position_mm.before.mean", 9.1, "mm")):
        print(_row(label, get(m, key), paper, unit), file=out)
    for name, v in m.get("methods", {}).items():
        print(_row(f"{name}: position after", get(v, "position_mm.after.mean"), None, "mm"), file=out)
        print(_row(f"{name}: orientation after", get(v, "orientation_deg.after.mean"), None, "deg"), file=out)
    for name, e in (get(m, "loop.errors_vs_truth") or {}).items():
        print(_row(f"loop {name} error vs truth: position", e.get("position_mm"), None, "mm")
              + f"  {e.get('angle_deg', float('nan')):.2f} deg", file=out)
    focal = get(m, "intrinsics.truth.focal_error_pct")
    if focal:
        print(_row("camera focal length error (fx; target 0.5)", abs(focal[0]), None, "%"), file=out)
    for label, key, unit in (("head-to-camera rotation error vs truth", "head_camera.truth.rotation_error_deg", "deg"),
                             ("head-to-camera translation error vs truth", "head_camera.truth.translation_error_mm", "mm")):
        print(_row(label, get(m, key), None, unit), file=out)
    for name, v in m.get("registration", {}).items():
        print(_row(f"misregistration {name} (median)", get(v, "pixels.median"), None, "px"), file=out)
    print("\ntargets:", file=out)
    for name, t in m.get("targets", {}).items():
        value = f"{t['value']:.2f}" if isinstance(t["value"], float) else str(t["value"])
        if t.get("load") is not None:
            value += f" (load {t['load']:.1f})"
        verdict = t.get("verdict", "not judged") if t["met"] is None else ("met" if t["met"] else "NOT MET")
        print(f"  {name:<40}{value:>10}  wanted {t['target']:<36} {verdict}", file=out)
    print("\nstep times (s): " + ", ".join(f"{k} {v:.1f}" for k, v in result.times_s.items()), file=out)
    for name, why in result.notes.items():
        print(f"note ({name}): {why}", file=out)
    for name, why in m.get("missing", {}).items():
        print(f"missing from the report: {name} ({why})", file=out)
    print(f"\nreport: {result.layout.report_html}", file=out)
