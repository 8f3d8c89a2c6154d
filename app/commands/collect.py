"""``arreg collect``: crash-safe sample collection into an SQLite journal; ``collect export|plan``.

The work is :func:`arreg.app.collection.run.run_collection`,
:func:`arreg.app.collection.export.export_journal` and
:func:`arreg.app.collection.replay_plan.write_plan`; this module checks the options, calls
them and prints their summary.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from arreg.app.commands.arg_types import count, positive, real
from arreg.app.commands.outputs import made_folder, output_file, output_folder
from arreg.calib.errors import InputError

# A journal streams to disk, but the operator orders the remaining sample ids as a list: a
# million samples is days of collection at a FOB's ~2 samples a second, and a few MB of ids.
MAX_SAMPLES = 1_000_000
# a plan holds its whole trajectory in memory before the atomic write (as arreg sim collect does)
MAX_PLAN_SAMPLES = 100_000
# readings averaged per sample: 1000 FOB readings are 10 s at 100 Hz, far past the paper's 11
MAX_READINGS = 1000
MAX_AUTOCONFIG_WAIT_S = 60.0  # the manual's wait is 0.6 s; the poll gives up at 10 s


def _numbers(text: str, option: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise InputError(None, option, f"expected comma-separated numbers, got {text!r}") from None
    if not all(math.isfinite(v) for v in values):
        raise InputError(None, option, f"expected finite numbers, got {text!r}")
    return values


def _orientation_grid(args):
    """``--orientations`` as an OrientationPlan, or None; the options are checked first."""
    if not args.orientations:
        if args.orientation_region is not None:
            raise InputError(None, "--orientation-region", "filters the --orientations grid: pass --orientations too")
        return None
    position = None if args.position is None else _numbers(args.position, "--position")
    if position is not None and len(position) != 3:
        raise InputError(None, "--position", f"expected X,Y,Z metres, got {args.position!r}")
    rolls = _numbers(args.rolls, "--rolls")
    from arreg.app.collection.sim_placement import OrientationPlan

    plan = OrientationPlan(position, args.az_step, args.el_step, rolls, args.orientation_region)
    if args.orientation_region is not None and not len(plan):
        raise InputError(None, "--orientation-region", f"no orientation of the grid lies in {args.orientation_region}")
    return plan


def _region(text: str) -> str:
    """``--orientation-region``: checked as ``[!]CENTER:RADIUS_DEG``, kept as text (the journal's meta)."""
    from arreg.tracking.sim.orientation_region import OrientationRegion

    try:
        return str(OrientationRegion.parse(text))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _duration_s(text: str | None, option: str) -> float | None:
    """``5ms``, ``0.5s`` or plain seconds as seconds; a one-line InputError otherwise."""
    if text is None:
        return None
    value, scale = text.strip(), 1.0
    for suffix, factor in (("ms", 1e-3), ("s", 1.0)):
        if value.endswith(suffix):
            value, scale = value[:-len(suffix)], factor
            break
    try:
        seconds = float(value) * scale
    except ValueError:
        raise InputError(None, option, f"expected a duration like 5ms or 0.5s, got {text!r}") from None
    if not (math.isfinite(seconds) and seconds > 0):
        raise InputError(None, option, f"must be positive and finite, got {text!r}")
    return seconds


def _freehand_options(args):
    """The freehand station options (None unless streaming trackers are collected)."""
    if args.truth is None and not (args.port or "").startswith("igtl://"):
        return None
    from arreg.app.collection.freehand import FreehandOptions

    given = {"tracker_readings": args.tracker_readings, "truth_readings": args.truth_readings,
             "max_skew_s": _duration_s(args.max_skew, "--max-skew"), "still_s": _duration_s(args.still, "--still"),
             "warmup_s": _duration_s(args.warmup, "--warmup")}
    return FreehandOptions(**{k: v for k, v in given.items() if v is not None})


def _station(station) -> None:
    print(f"\a{station.line()}", file=sys.stderr, flush=True)


def _log(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def run_collect(args) -> int:
    if args.journal is None:
        raise InputError(None, "--journal", "required: the SQLite file the samples are committed to")
    if not args.resume:  # a resumed journal is an input: its reader names what is wrong with it
        output_file(args.journal)
        if Path(args.journal).exists():
            raise InputError(args.journal, None, "journal already exists: pass --resume to continue it, "
                                                 "or choose a new file")
    grid = _orientation_grid(args)
    freehand = _freehand_options(args)
    from arreg.app.collection.run import run_collection

    s = run_collection(
        args.journal, args.samples, resume=args.resume, lab=args.lab, port=args.port, seed=args.seed,
        tracker_readings=args.tracker_readings, truth_readings=args.truth_readings, aux=args.aux,
        truth_replay=args.truth_replay, orientations=grid, plan=args.plan, clock_origin_s=args.clock_origin,
        autoconfig_wait_s=args.autoconfig_wait, show_progress=not args.quiet,
        on_start=(lambda k: _log(f"taking {k}")) if args.log_samples else None,
        on_sample=(lambda st: _log(f"committed {st.last.k} {'kept' if st.last.kept else 'rejected'}"))
        if args.log_samples else None, truth=args.truth, freehand=freehand,
        on_station=None if args.quiet_stations else _station)
    if args.json:
        print(json.dumps(s.to_json(), indent=2))
    else:
        print(s.line())
    return 0


def run_plan(args) -> int:
    output_folder(args.output)
    from arreg.app.collection.replay_plan import write_plan

    with made_folder(args.output) as folder:  # removed again if the plan fails before writing into it
        written = write_plan(args.lab, args.samples, args.seed, folder, args.dwell, args.settle,
                             args.tracker_readings, args.truth_readings)
    summary, plan = written.to_json(), written.plan
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"wrote {summary['plan']}: {plan.samples} samples, {plan.dwell_s:g} s each (cycle {plan.cycle_s:g} s)\n"
              f"  emulator: arreg emulate fob --link LINK --lab {plan.lab} --trajectory {summary['trajectory']}\n"
              f"  host:     arreg collect --port LINK --plan {summary['plan']} --journal J.sqlite")
    return 0


def run_export(args) -> int:
    output_file(args.output)
    if args.aux:
        from arreg.app.collection.reclose import export_reclosed

        summary = export_reclosed(args.journal_file, args.output, args.aux, kept_only=args.kept_only)
    else:
        from arreg.app.collection.export import export_journal

        summary = export_journal(args.journal_file, args.output, kept_only=args.kept_only)
    if args.json:
        print(json.dumps(summary.to_json()))
    else:
        print(summary.line())
    return 0


def configure(p) -> None:
    p.description = ("Per sample, take N FOB readings and M truth readings and commit them to an SQLite (WAL) "
                     "journal at once: killing the process loses at most the sample in progress, --resume "
                     "continues the same session (sample k depends only on the seed and k). "
                     "`arreg collect export JOURNAL -o FILE.csv` writes the interchange CSV. A FOB on a serial "
                     "port (`arreg emulate fob --link P`) replays a session written by `arreg collect plan`: "
                     "`arreg collect --port P --plan DIR/plan.json`. Two streaming trackers on one body (`--port "
                     "igtl://H:P/EMSensorToTracker --truth igtl://H:P/MarkerToTracker`, try `arreg emulate plus`) "
                     "are collected freehand: the clocks' offset is found from the motion, and a station is taken "
                     "whenever both hold still.")
    p.add_argument("--lab", help="simulated lab name or TOML (e.g. unc-lab)")
    p.add_argument("--port", help="sim://[LAB] for the in-process emulator (default), a serial port, or "
                                  "igtl://HOST:PORT/DEVICE (an OpenIGTLink stream; with --truth)")
    p.add_argument("--samples", type=count(1, MAX_SAMPLES),
                   help=f"samples in the session, 1..{MAX_SAMPLES} (default: a resumed session's, a plan's, "
                        "or the orientation grid's)")
    p.add_argument("--tracker-readings", dest="tracker_readings", type=count(1, MAX_READINGS),
                   help="FOB readings per sample (default 11, or a resumed session's / a plan's)")
    p.add_argument("--truth-readings", dest="truth_readings", type=count(1, MAX_READINGS),
                   help="truth readings per sample (default 3, or a resumed session's / a plan's)")
    p.add_argument("--journal", help="SQLite journal file")
    p.add_argument("--resume", action="store_true", help="continue the session in --journal")
    p.add_argument("--seed", type=count(0), help="session seed (default 0, or a resumed session's / a plan's)")
    p.add_argument("--aux", help="auxiliary transforms JSON (arreg loop calibrate -o); default: the simulator's truth")
    p.add_argument("--truth-replay", dest="truth_replay", help="interchange CSV whose truth rows replay a truth tracker")
    o = p.add_argument_group("fixed position, varying orientation (paper §4.7; simulated lab)")
    o.add_argument("--orientations", action="store_true",
                   help="hold the receiver at --position and turn it through an azimuth x elevation x roll grid "
                        "(one sample per orientation; --samples N takes the grid's first N, default all)")
    o.add_argument("--position", help="X,Y,Z metres in the transmitter frame (default: the lab volume's centre)")
    o.add_argument("--az-step", dest="az_step", type=real(0.0, 360.0, open_minimum=True), default=20.0,
                   help="azimuth step over -180..180 deg, deg (0 < step <= 360; default %(default)s)")
    o.add_argument("--el-step", dest="el_step", type=real(0.0, 120.0, open_minimum=True), default=20.0,
                   help="elevation step over ±60 deg, deg (0 < step <= 120; default %(default)s)")
    o.add_argument("--rolls", default="0", help="roll angles, deg, comma-separated (default %(default)s); --rolls=-40,0,40")
    o.add_argument("--orientation-region", dest="orientation_region", type=_region, metavar="[!]CENTER:RADIUS_DEG",
                   help="keep only the grid's orientations within RADIUS_DEG deg (geodesic) of CENTER (roll,pitch,yaw "
                        "deg, or 'level': the receiver's axes along the transmitter's), or with a leading '!' at "
                        "least that far; e.g. 'level:70' for a training set, '!level:110' for its test set "
                        "(default: the whole grid)")
    r = p.add_argument_group("a FOB on a serial port replaying a plan (arreg collect plan)")
    r.add_argument("--plan", help="plan.json: read each sample while the emulator on --port holds it; the plan's "
                                  "truth.csv is the truth replay and its lab/seed/samples the defaults")
    r.add_argument("--clock-origin", dest="clock_origin", type=real(),
                   help="time.monotonic() of the emulator's clock origin, s (default: the link's creation time)")
    r.add_argument("--autoconfig-wait", dest="autoconfig_wait",
                   type=real(0.0, MAX_AUTOCONFIG_WAIT_S, open_minimum=True), default=None,
                   help="fixed seconds to wait after AUTO-CONFIG (default: poll the flock status until "
                        "every unit runs, at least the manual's 0.6 s, at most 10 s)")
    f = p.add_argument_group("freehand stations from two streaming trackers (OpenIGTLink, e.g. PlusServer)")
    f.add_argument("--truth", help="the truth stream beside an igtl:// --port, e.g. igtl://127.0.0.1:18944/MarkerToTracker "
                                   "(both read at once; a station is taken whenever both hold still)")
    f.add_argument("--max-skew", dest="max_skew", help="reject a pair whose nearest truth reading is further "
                                                        "than this (default 5ms)")
    f.add_argument("--still", help="how long both streams must hold still for a station (default 0.5s)")
    f.add_argument("--warmup", help="motion to see before the clock offset is first estimated (default 8s)")
    f.add_argument("--quiet-stations", dest="quiet_stations", action="store_true",
                   help="no beep line on stderr per station taken")
    p.add_argument("--json", action="store_true", help="print the summary as JSON on stdout")
    p.add_argument("--quiet", "--no-progress", dest="quiet", action="store_true", help="no progress bar")
    p.add_argument("--log-samples", dest="log_samples", action="store_true",
                   help="one stderr line per sample: 'taking K' when it is read, 'committed K kept|rejected' after "
                        "its transaction (for logs and supervisors)")
    p.set_defaults(func=run_collect)
    sub = p.add_subparsers(dest="collect_action", metavar="export|plan")
    e = sub.add_parser("export", help="write a journal's samples as an interchange CSV",
                       description="Write every committed sample (truth in the transmitter frame) to an interchange "
                                   "CSV, atomically.")
    e.add_argument("journal_file", metavar="JOURNAL", help="SQLite journal written by arreg collect")
    e.add_argument("-o", "--output", required=True, help="output CSV")
    e.add_argument("--kept-only", dest="kept_only", action="store_true", help="only samples within the noise cut-offs")
    e.add_argument("--aux", help="auxiliary transforms JSON (arreg loop calibrate -o): re-close the truth rows through "
                                 "it (a freehand journal's truth is the marker's own pose until then)")
    e.add_argument("--json", action="store_true", help="print the result as JSON")
    e.set_defaults(func=run_export)
    pl = sub.add_parser("plan", help="write a simulated session for a FOB emulator on a serial port to replay",
                        description="Write the simulated operator's session as trajectory.csv (true receiver poses "
                                    "for `arreg emulate fob --trajectory`; sample k held for --dwell seconds from "
                                    "k*dwell, repeating), truth.csv (the simulated arm's readings, for the host) and "
                                    "plan.json (for `arreg collect --plan`).")
    pl.add_argument("--lab", default="unc-lab", help="simulated lab (default unc-lab)")
    pl.add_argument("--samples", type=count(1, MAX_PLAN_SAMPLES), required=True,
                    help=f"samples in the session, 1..{MAX_PLAN_SAMPLES} (held in memory until written)")
    pl.add_argument("--seed", type=count(0), default=0, help="session seed (default %(default)s)")
    pl.add_argument("--dwell", type=positive, default=0.3, help="seconds each sample is held, s (default %(default)s)")
    pl.add_argument("--settle", type=positive, default=0.08,
                    help="seconds after arriving before it is read, s (default %(default)s)")
    pl.add_argument("--tracker-readings", dest="tracker_readings", type=count(1, MAX_READINGS), default=11,
                    help="FOB readings per sample (default %(default)s)")
    pl.add_argument("--truth-readings", dest="truth_readings", type=count(1, MAX_READINGS), default=3,
                    help="truth readings per sample (default %(default)s)")
    pl.add_argument("-o", "--output", required=True, help="folder to write the plan to")
    pl.add_argument("--json", action="store_true", help="print the result as JSON")
    pl.set_defaults(func=run_plan)
