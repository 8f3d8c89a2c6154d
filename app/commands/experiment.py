"""``arreg experiment NAME|all``: the paper's experiments on the simulated labs (arreg.app.studies.paper_experiments)."""
from __future__ import annotations

import json
import math
import sys

from arreg.app.commands.arg_types import count

# ~80x the paper's 12801: every sample is held in memory by the correction builds
MAX_SAMPLES = 1_000_000

# arreg.app.studies.paper_experiments.EXPERIMENTS, in its order, named here so that --help and a
# wrong name cost no numpy (a test keeps the two equal)
EXPERIMENT_NAMES = ("dependent", "independent", "outdoor", "orientation", "resolution")


def configure(p) -> None:
    p.description = ("Run the paper's §4.2-§4.7 experiments on the simulated UNC lab (and the "
                     "outdoor lab) and print our numbers beside the paper's.")
    p.add_argument("name", choices=[*EXPERIMENT_NAMES, "all"], help="experiment to run")
    p.add_argument("--lab", default="unc-lab", help="lab TOML or name under assets/labs (default unc-lab)")
    p.add_argument("--outdoor-lab", default="outdoors", help="metal-poor lab for 'outdoor' (default outdoors)")
    p.add_argument("--samples", type=count(10, MAX_SAMPLES), default=12801,
                   help=f"calibration samples to collect, 10-{MAX_SAMPLES} (default 12801)")
    p.add_argument("--test-samples", type=count(1, MAX_SAMPLES), default=300,
                   help=f"samples per independent test set, 1-{MAX_SAMPLES} (default 300)")
    p.add_argument("--seed", type=count(0), default=1,
                   help="collection seed, an integer >= 0 (default 1; test sets use seed+1000..)")
    p.add_argument("--json", action="store_true", help="print results as JSON on stdout")
    p.set_defaults(func=_run)


def _f(x: float, nd: int = 1) -> str:
    return "nan" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.{nd}f}"


def _before_after(name: str, r: dict) -> list[str]:
    o, p = r["ours"], r["paper"]
    lines = [f"§{'4.3' if name == 'dependent' else '4.4'} {name}: {o['evaluated']} samples inside the table "
             f"(paper {p['samples']})", f"{'':26}{'ours':>16}{'paper':>16}"]
    for q, unit in (("position_mm", "mm"), ("orientation_deg", "deg")):
        for when in ("before", "after"):
            s, ps = o[q][when], p[q][when]
            lines.append(f"{q.split('_')[0]:12}{when:7}{unit:>4} mean/max {_f(s['mean']):>6} /{_f(s['max']):>6}"
                         f"   {_f(ps['mean']):>6} /{_f(ps['max']):>6}")
    w = o["worse"]
    lines.append(f"made worse: position {w['position']}, orientation {w['orientation']}, both {w['both']}"
                 + (f"   (paper {p['worse']['position']}, {p['worse']['orientation']}, {p['worse']['both']})"
                    if "worse" in p else ""))
    return lines


def _report(name: str, r: dict) -> list[str]:
    from arreg.app.studies.paper_experiments import TARGETS

    if name == "dependent":
        return _before_after(name, r)
    if name == "independent":
        red = r["reduction_percent"]
        lines = _before_after(name, r)
        lines.append(f"reduction: position {_f(red['position'])} % (paper 79, target >= "
                     f"{TARGETS['position_reduction_percent']:.0f}: {'ok' if r['targets']['position_reduction_ok'] else 'MISSED'}), "
                     f"orientation {_f(red['orientation'])} % (paper 40, target >= "
                     f"{TARGETS['orientation_reduction_percent']:.0f}: {'ok' if r['targets']['orientation_reduction_ok'] else 'MISSED'})")
        lines.append(f"position error that changes with orientation alone (no position-indexed table can remove it): "
                     f"{_f(r['orientation_dependent_position_mm'])} mm mean")
        fr = r["error_frames"]
        lines.append("error frame: " + ", ".join(f"{k} {_f(v['orientation_deg_after_mean'], 2)} deg after" for k, v in fr.items())
                     + f" -> {r['better_error_frame']} corrects better")
        lines.append(f"{'method':18}{'pos mm after':>14}{'ori deg after':>15}{'worse pos/ori':>15}")
        for m, e in r["methods"].items():
            lines.append(f"{m:18}{_f(e['position_mm']['after']['mean']):>14}{_f(e['orientation_deg']['after']['mean'], 2):>15}"
                         f"{e['worse']['position']:>8}/{e['worse']['orientation']}")
        return lines
    if name == "outdoor":
        o, p, c = r["ours"], r["paper"], r["corrected_lab_mean"]
        return [f"§4.5 outdoor, uncorrected, {o['samples']} samples < 1 m (paper {p['samples']})",
                f"position mean/max mm    ours {_f(o['position_mm']['mean'])} / {_f(o['position_mm']['max'])}"
                f"   paper {p['position_mm']['mean']} / {p['position_mm']['max']}",
                f"orientation mean/max deg ours {_f(o['orientation_deg']['mean'], 2)} / {_f(o['orientation_deg']['max'], 2)}"
                f"   paper {p['orientation_deg']['mean']} / {p['orientation_deg']['max']}",
                f"corrected lab mean: {_f(c['position_mm'])} mm, {_f(c['orientation_deg'], 2)} deg -> better than outdoors: "
                f"position {r['corrected_lab_better']['position']}, orientation {r['corrected_lab_better']['orientation']} "
                "(paper: both)"]
    if name == "orientation":
        lines = ["§4.7 fixed position, azimuth × elevation (paper: error is a coherent function of orientation)"]
        for t in r["ours"]:
            b, a = t["before_deg"], t["after_deg"]
            lines.append(f"trial {t['trial']} at {[round(v, 2) for v in t['position_m']]} m, {t['orientations']} orientations: "
                         f"error {_f(b['min'], 2)}..{_f(b['max'], 2)} deg (std {_f(b['std'], 2)}) before, "
                         f"{_f(a['min'], 2)}..{_f(a['max'], 2)} (std {_f(a['std'], 2)}) after; measured position moves "
                         f"{_f(t['measured_position_spread_mm'])} mm with orientation")
        return lines
    o, p = r["ours"], r["paper"]
    return [f"§4.2 table resolution over {o['points']} grid points: position {_f(o['position_mm_mean'], 2)} mm "
            f"(paper {p['position_mm_mean']}), orientation {_f(o['orientation_deg_mean'], 2)} deg "
            f"(paper {p['orientation_deg_mean']})"]


def _run(args) -> int:
    from arreg.app.studies.paper_experiments import Context, run_experiments

    ctx = Context(lab=args.lab, outdoor_lab=args.outdoor_lab, samples=args.samples, test_samples=args.test_samples,
                  seed=args.seed)
    names = None if args.name == "all" else [args.name]
    result = run_experiments(ctx, names, on_start=lambda name: print(f"running {name} ...", file=sys.stderr, flush=True),
                             on_done=None if args.json else lambda name, r: print("\n".join(_report(name, r)) + "\n"))
    if args.json:
        print(json.dumps(result.to_json(), indent=2, default=float))
    return 0
