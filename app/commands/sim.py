"""``arreg sim survey`` and ``arreg sim collect``: the simulated lab's errors and a collection session."""
from __future__ import annotations

import json
import os
import sys
from pathlib import Path

from arreg.calib.errors import InputError
from arreg.calib.provenance import package_version
from arreg.calib.readings_csv import write_readings
from arreg.calib.samples import summarize_samples
from arreg.tracking.resources import lab_path
from arreg.tracking.sim.lab import Lab
from arreg.tracking.sim.operator import ORIENTATION_PROFILES, collect_readings
from arreg.tracking.sim.survey import run_survey
from arreg.app.progress import progress


_ROWS = (("mean_position_mm", "mean position (mm)"), ("max_position_mm", "max position (mm)"),
         ("mean_orientation_deg", "mean orientation (deg)"), ("max_orientation_deg", "max orientation (deg)"))


def _print_survey(r: dict) -> None:
    o, p = r["ours"], r["paper"]
    print(f"lab {r['lab']}  receiver {r['receiver_serial']}  region {r['region']}  {o['n']} poses  seed {r['seed']}")
    print(f"{'':22s}{'simulated':>12s}  {p['label']}")
    for key, label in _ROWS:
        print(f"{label:22s}{o[key]:12.1f}  {p[key]:.1f}")
    print("\nby distance from the transmitter (single readings; noise = 11-reading bounding-box diagonal, still receiver)")
    print(f"{'range m':>9s} {'pos mm':>7s} {'max':>6s} {'ori deg':>7s} {'max':>5s} {'noise mm':>8s} {'p90':>5s} "
          f"{'ori noise':>9s} {'>cutoff':>7s}")
    for b in r["by_distance"]:
        lo, hi = b["range_m"]
        print(f"{lo:4.1f}-{hi:3.1f} {b['mean_position_mm']:7.1f} {b['max_position_mm']:6.1f} {b['mean_orientation_deg']:7.2f} "
              f"{b['max_orientation_deg']:5.1f} {b['median_noise_position_mm']:8.2f} {b['p90_noise_position_mm']:5.1f} "
              f"{b['median_noise_orientation']:9.4f} {100 * b['over_cutoff_fraction']:6.1f}%")
    s = r["orientation_sweep"]
    print(f"\norientation error (deg) at fixed position {s['position_m']} m, roll 0, noise-free "
          f"(spread {s['range_deg']:.2f} deg):")
    print("elev\\azim " + "".join(f"{a:7.0f}" for a in s["azimuths_deg"]))
    for el, row in zip(s["elevations_deg"], s["error_deg"]):
        print(f"{el:9.0f} " + "".join(f"{v:7.2f}" for v in row))
    if "session" in r:
        so, sp = r["session"]["ours"], r["session"]["paper"]
        print(f"\ncollection session: {so['samples']} samples, {so['rejected']} rejected by the noise cut-offs "
              f"({100 * so['rejected'] / so['samples']:.1f} %; paper 1787 of 12801 = 14.0 %), "
              f"{so['n']} kept, readings averaged")
        ref = sp or {}
        print(f"{'':22s}{'simulated':>12s}  {ref.get('label', '(no paper reference)')}")
        for key, label in _ROWS:
            print(f"{label:22s}{so[key]:12.1f}  {ref[key]:.1f}" if sp else f"{label:22s}{so[key]:12.1f}")


def sim_survey(args) -> int:
    lab = Lab.from_toml(lab_path(args.lab))
    result = run_survey(lab, args.poses, args.seed, args.session)
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        _print_survey(result)
    return 0


def sim_collect(args) -> int:
    path = lab_path(args.lab)
    lab = Lab.from_toml(path)
    folder = Path(args.output).resolve().parent
    while not folder.exists():  # atomic_write creates missing folders: check the first existing one
        folder = folder.parent
    if not os.access(folder, os.W_OK):  # fail before the session, not after it
        raise InputError(args.output, None, f"cannot write: {folder} is not writable")
    with progress(disable=args.quiet) as bar:
        task = bar.add_task("collect", total=args.samples, status="")
        readings = collect_readings(lab, args.samples, args.seed, args.first_sample,
                                    on_chunk=lambda n: bar.update(task, advance=n), profile=args.orientations)
    samples = summarize_samples(readings)
    kept = int(samples.quiet_mask().sum())
    comments = [f"arreg sim collect, arreg {package_version()}", f"lab: {lab.name}", f"lab_path: {path}", f"seed: {args.seed}",
                f"receiver_serial: {lab.receiver_serial}",
                f"samples: {args.first_sample}..{args.first_sample + args.samples - 1}",
                "x,y,z metres in the transmitter frame; q receiver2transmitter (w,x,y,z); truth = Faro arm through the loop"]
    if args.orientations != "human":  # the default file stays as it was
        comments.insert(5, f"orientations: {args.orientations}")
    try:
        write_readings(args.output, readings, comments)
    except OSError as exc:
        raise InputError(args.output, None, f"cannot write: {exc.strerror or exc}") from None
    summary = {"output": str(args.output), "lab": lab.name, "receiver_serial": lab.receiver_serial, "seed": args.seed,
               "orientations": args.orientations, "samples": args.samples, "rows": len(readings), "quiet_samples": kept,
               "rejected_samples": args.samples - kept}
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"wrote {len(readings)} rows ({args.samples} samples) to {args.output}; "
              f"{args.samples - kept} samples fail the paper's noise cut-offs (paper: 1787 of 12801)", file=sys.stderr)
    return 0


def _at_least(minimum: int):
    def parse(text: str) -> int:
        value = int(text)
        if value < minimum:
            raise ValueError(text)
        return value
    parse.__name__ = "positive integer" if minimum else "non-negative integer"  # argparse's error text
    return parse


_positive, _non_negative = _at_least(1), _at_least(0)


def configure(parser) -> None:
    sim = parser
    sim.description = "The physics-based simulated lab that stands in for the FOB, Faro arm and room."
    sub = sim.add_subparsers(dest="sim_command", metavar="SUBCOMMAND", required=True)
    survey = sub.add_parser("survey", help="print the lab's tracker errors beside the paper's",
                            description="Errors of the simulated FOB at random poses in the lab's survey region, by "
                                        "distance, its noise metrics, and orientation error over azimuth x elevation.")
    survey.add_argument("--lab", default="unc-lab", help="lab TOML path or name under assets/labs (default unc-lab)")
    survey.add_argument("--poses", type=_positive, default=720, help="random poses (default 720, the paper's test set size)")
    survey.add_argument("--seed", type=_non_negative, default=0, help="random seed (default 0)")
    survey.add_argument("--session", type=_non_negative, default=2000, metavar="N",
                        help="also simulate an N-sample collection session (default 2000; 0 skips it)")
    survey.add_argument("--json", action="store_true", help="print the results as JSON on stdout")
    survey.set_defaults(func=sim_survey)
    collect = sub.add_parser("collect", help="simulate a collection session into an interchange CSV",
                             description="A person collecting samples with the Faro arm in the simulated lab: 11 FOB "
                                         "and 3 Faro readings per sample, written as the interchange CSV.")
    collect.add_argument("--lab", default="unc-lab", help="lab TOML path or name (default unc-lab)")
    collect.add_argument("--samples", type=_positive, required=True, help="number of samples")
    collect.add_argument("--seed", type=_non_negative, default=0, help="session seed; sample k depends only on (seed, k)")
    collect.add_argument("--first-sample", type=_non_negative, default=0, help="id of the first sample (to extend a session)")
    collect.add_argument("--orientations", choices=ORIENTATION_PROFILES, default="human",
                         help="receiver orientations: human (held level, any azimuth) or hmd (restricted to the head "
                              "rig's views of the board, outside-looking-in); default human")
    collect.add_argument("-o", "--output", required=True, help="interchange CSV to write")
    collect.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    collect.add_argument("--quiet", action="store_true", help="no progress bar")
    collect.set_defaults(func=sim_collect)
