"""``arreg collect``: crash-safe sample collection into an SQLite journal; ``arreg collect export``."""
from __future__ import annotations

import contextlib
import json
import sys
from pathlib import Path

import numpy as np

from arreg.calib.errors import InputError
from arreg.calib.importers.auxiliary_json import load_auxiliary, parse_auxiliary
from arreg.app.collection.collector import CutOffs, collect, remaining
from arreg.app.collection.export import export_journal
from arreg.app.collection.journal import Journal
from arreg.app.progress import progress

# Options a resumed session must keep (the journal's values are used when they are omitted).
SESSION_KEYS = ("lab", "port", "seed", "tracker_readings", "truth_readings")
DEFAULTS = {"port": "sim://", "seed": 0, "tracker_readings": 11, "truth_readings": 3}


def _settings(args, stored: dict | None) -> dict:
    given = {k: getattr(args, k) for k in SESSION_KEYS if getattr(args, k) is not None}
    if stored is None:
        return {**DEFAULTS, **given}
    for k, v in given.items():
        if k in stored and stored[k] != v:
            raise InputError(args.journal, f"meta {k}", f"--resume with {k}={v!r} but the session has {stored[k]!r}")
    return {**DEFAULTS, **{k: stored[k] for k in SESSION_KEYS if k in stored}, **given}


def _numbers(text: str, option: str) -> tuple[float, ...]:
    try:
        return tuple(float(v) for v in text.split(","))
    except ValueError:
        raise InputError(None, option, f"expected comma-separated numbers, got {text!r}") from None


def _orientation_plan(args, stored: dict | None):
    """The §4.7 plan of ``--orientations`` (a resumed session keeps its own), or None."""
    from arreg.app.collection.sim_placement import OrientationPlan

    if stored is not None and "orientations" in stored:
        return OrientationPlan.from_meta(stored["orientations"])
    if stored is not None and args.orientations:
        raise InputError(args.journal, "meta orientations", "--resume --orientations, but the session is not one")
    if not args.orientations:
        return None
    position = None if args.position is None else _numbers(args.position, "--position")
    if position is not None and len(position) != 3:
        raise InputError(None, "--position", f"expected X,Y,Z metres, got {args.position!r}")
    if args.az_step <= 0 or args.el_step <= 0:
        raise InputError(None, "--az-step/--el-step", "must be positive")
    return OrientationPlan(position, args.az_step, args.el_step, _numbers(args.rolls, "--rolls"))


def _replay_plan(args, stored: dict | None):
    """``--plan`` (a resumed session keeps its own): the plan and its folder; for a new session
    its lab, seed, sample count and readings per sample are the defaults of omitted options."""
    from arreg.app.collection.replay_plan import load_plan

    path = args.plan
    if path is None and stored is not None and "plan" in stored:
        path = Path(stored["plan"]["folder"]) / "plan.json"
    if path is None:
        return None
    plan, folder = load_plan(path)
    # a resumed session's own settings (its sample count among them) come from the journal
    for key in ("lab", "seed", "samples", "tracker_readings", "truth_readings") if stored is None else ():
        if getattr(args, key) is None:
            setattr(args, key, getattr(plan, key))
    return plan, folder


def run_collect(args) -> int:
    if args.journal is None:
        raise InputError(None, "--journal", "required: the SQLite file the samples are committed to")
    stored = None
    if args.resume:
        with Journal.open(args.journal, writable=False) as j:
            stored = j.meta()
    replay = _replay_plan(args, stored)
    s = _settings(args, stored)
    plan = _orientation_plan(args, stored)
    total = args.samples if args.samples is not None else (stored or {}).get("samples")
    if plan is not None:  # the grid's first --samples orientations (all by default)
        if total is not None and total > len(plan):
            raise InputError(None, "--samples", f"the orientation grid has {len(plan)} samples, fewer than {total}")
        total = len(plan) if args.samples is None else total
    if total is None or total < 1:
        raise InputError(None, "--samples", "required: how many samples the session takes (>= 1)")
    aux = load_auxiliary(args.aux) if args.aux else None
    if stored is not None:
        # A resumed session closes its truth readings with the loop it started with.
        used = parse_auxiliary(stored.get("truth", {}).get("aux"), f"{args.journal} meta truth.aux")
        if aux is not None and (not np.allclose(aux.receiver2tip.as_matrix(), used.receiver2tip.as_matrix())
                                or not np.allclose(aux.base2transmitter.as_matrix(), used.base2transmitter.as_matrix())):
            raise InputError(args.aux, None, "--resume with other auxiliary transforms than the session's")
        aux = used
    from arreg.app.collection.session import open_session  # devices (and the simulated lab) load only here

    with contextlib.ExitStack() as stack:
        # The journal must be able to take the whole session before any device is touched.
        if args.resume:
            journal = stack.enter_context(Journal.open(args.journal, planned_samples=total))
        else:
            Journal.check_new(args.journal, total)
        session = open_session(s["port"], s.get("lab"), s["seed"], s["tracker_readings"], s["truth_readings"],
                               total, CutOffs(), aux, args.truth_replay, orientations=plan, replay=replay,
                               clock_origin_s=args.clock_origin, autoconfig_wait_s=args.autoconfig_wait)
        stack.callback(session.close)
        if args.resume:
            journal.set_meta("samples", total)
            journal.set_meta("resumed", stored.get("resumed", 0) + 1)
        else:
            journal = stack.enter_context(Journal.create(args.journal, session.meta, planned_samples=total))
        todo = remaining(journal, total)
        if hasattr(session.operator, "order"):  # an operator on a schedule starts where the schedule is
            todo = session.operator.order(todo)
        with progress(disable=args.no_progress) as bar:
            task = bar.add_task("collect", total=total, completed=total - len(todo), status="")

            def on_sample(st) -> None:
                bar.update(task, advance=1, status=st.status())
                if args.log_samples:
                    verdict = "kept" if st.last.kept else "rejected"
                    print(f"committed {st.last.k} {verdict}", file=sys.stderr, flush=True)

            state = collect(journal, session.fob, session.truth, todo, s["tracker_readings"], s["truth_readings"],
                            session.operator, on_sample=on_sample, period_s=session.period_s,
                            on_start=(lambda k: print(f"taking {k}", file=sys.stderr, flush=True))
                            if args.log_samples else None)
        committed = len(journal.committed())
        kept, rejected = journal.counts()
    summary = {"journal": str(args.journal), "samples_planned": total, "committed": committed, "kept": kept,
               "rejected": rejected, "taken_this_run": state.done_this_run, "unplaceable": state.skipped,
               "rate_samples_per_s": round(state.rate(), 2), "seed": s["seed"], "lab": s.get("lab") or s["port"]}
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(f"{committed} of {total} samples committed to {args.journal} "
              f"({kept} kept, {rejected} rejected by the noise cut-offs; {state.done_this_run} this run at "
              f"{summary['rate_samples_per_s']:.1f}/s" + (f"; {state.skipped} unplaceable" if state.skipped else "")
              + ")", file=sys.stderr if args.json else sys.stdout)
    return 0


def run_plan(args) -> int:
    from arreg.app.collection.replay_plan import write_plan

    plan = write_plan(args.lab, args.samples, args.seed, args.output, args.dwell, args.settle,
                      args.tracker_readings, args.truth_readings)
    out = Path(args.output)
    summary = {"plan": str(out / "plan.json"), "trajectory": str(out / plan.trajectory), "truth": str(out / plan.truth),
               "samples": plan.samples, "cycle_s": plan.cycle_s}
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"wrote {summary['plan']}: {plan.samples} samples, {plan.dwell_s:g} s each (cycle {plan.cycle_s:g} s)\n"
              f"  emulator: arreg emulate fob --link LINK --lab {plan.lab} --trajectory {summary['trajectory']}\n"
              f"  host:     arreg collect --port LINK --plan {summary['plan']} --journal J.sqlite")
    return 0


def run_export(args) -> int:
    n = export_journal(args.journal_file, args.output, kept_only=args.kept_only)
    if args.json:
        print(json.dumps({"journal": args.journal_file, "output": args.output, "samples": n}))
    else:
        print(f"wrote {n} samples to {args.output}")
    return 0


def configure(parser) -> None:
    p = parser
    p.description = ("Per sample, take N FOB readings and M truth readings and commit them to an SQLite (WAL) "
                    "journal at once: killing the process loses at most the sample in progress, --resume "
                    "continues the same session (sample k depends only on the seed and k). "
                    "`arreg collect export JOURNAL -o FILE.csv` writes the interchange CSV. A FOB on a serial "
                    "port (`arreg emulate fob --link P`) replays a session written by `arreg collect plan`: "
                    "`arreg collect --port P --plan DIR/plan.json`.")
    p.add_argument("--lab", help="simulated lab name or TOML (e.g. unc-lab)")
    p.add_argument("--port", help="sim://[LAB] for the in-process emulator (default), or a serial port")
    p.add_argument("--samples", type=int, help="samples in the session")
    p.add_argument("--tracker-readings", dest="tracker_readings", type=int, help="FOB readings per sample (11)")
    p.add_argument("--truth-readings", dest="truth_readings", type=int, help="truth readings per sample (3)")
    p.add_argument("--journal", help="SQLite journal file")
    p.add_argument("--resume", action="store_true", help="continue the session in --journal")
    p.add_argument("--seed", type=int, help="session seed (0)")
    p.add_argument("--aux", help="auxiliary transforms JSON (arreg loop calibrate -o); default: the simulator's truth")
    p.add_argument("--truth-replay", dest="truth_replay", help="interchange CSV whose truth rows replay a truth tracker")
    o = p.add_argument_group("fixed position, varying orientation (paper §4.7; simulated lab)")
    o.add_argument("--orientations", action="store_true",
                   help="hold the receiver at --position and turn it through an azimuth x elevation x roll grid "
                        "(one sample per orientation; --samples N takes the grid's first N, default all)")
    o.add_argument("--position", help="X,Y,Z metres in the transmitter frame (default: the lab volume's centre)")
    o.add_argument("--az-step", dest="az_step", type=float, default=20.0, help="azimuth step, deg (-180..180; 20)")
    o.add_argument("--el-step", dest="el_step", type=float, default=20.0, help="elevation step, deg (±60; 20)")
    o.add_argument("--rolls", default="0", help="roll angles, deg, comma-separated (0); --rolls=-40,0,40")
    r = p.add_argument_group("a FOB on a serial port replaying a plan (arreg collect plan)")
    r.add_argument("--plan", help="plan.json: read each sample while the emulator on --port holds it; the plan's "
                                  "truth.csv is the truth replay and its lab/seed/samples the defaults")
    r.add_argument("--clock-origin", dest="clock_origin", type=float,
                   help="time.monotonic() of the emulator's clock origin (default: the link's creation time)")
    r.add_argument("--autoconfig-wait", dest="autoconfig_wait", type=float, default=None,
                   help="fixed seconds to wait after AUTO-CONFIG (default: poll the flock status until "
                        "every unit runs, at least the manual's 0.6 s, at most 10 s)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON on stdout")
    p.add_argument("--no-progress", dest="no_progress", action="store_true", help="no progress bar")
    p.add_argument("--log-samples", dest="log_samples", action="store_true",
                   help="one stderr line per sample: 'taking K' when it is read, 'committed K kept|rejected' after "
                        "its transaction (for logs and supervisors)")
    p.set_defaults(func=run_collect)
    sub = p.add_subparsers(dest="collect_action", metavar="export|plan")
    e = sub.add_parser("export", help="write a journal's samples as an interchange CSV",
                       description="Write every committed sample (truth in the transmitter frame) to an interchange "
                                   "CSV, atomically.")
    e.add_argument("journal_file", metavar="JOURNAL")
    e.add_argument("-o", "--output", required=True, help="output CSV")
    e.add_argument("--kept-only", dest="kept_only", action="store_true", help="only samples within the noise cut-offs")
    e.add_argument("--json", action="store_true", help="print the result as JSON")
    e.set_defaults(func=run_export)
    pl = sub.add_parser("plan", help="write a simulated session for a FOB emulator on a serial port to replay",
                        description="Write the simulated operator's session as trajectory.csv (true receiver poses "
                                    "for `arreg emulate fob --trajectory`; sample k held for --dwell seconds from "
                                    "k*dwell, repeating), truth.csv (the simulated arm's readings, for the host) and "
                                    "plan.json (for `arreg collect --plan`).")
    pl.add_argument("--lab", default="unc-lab", help="simulated lab (default unc-lab)")
    pl.add_argument("--samples", type=int, required=True, help="samples in the session")
    pl.add_argument("--seed", type=int, default=0, help="session seed (0)")
    pl.add_argument("--dwell", type=float, default=0.3, help="seconds each sample is held (0.3)")
    pl.add_argument("--settle", type=float, default=0.08, help="seconds after arriving before it is read (0.08)")
    pl.add_argument("--tracker-readings", dest="tracker_readings", type=int, default=11, help="FOB readings per sample")
    pl.add_argument("--truth-readings", dest="truth_readings", type=int, default=3, help="truth readings per sample")
    pl.add_argument("-o", "--output", required=True, help="folder to write the plan to")
    pl.add_argument("--json", action="store_true", help="print the result as JSON")
    pl.set_defaults(func=run_plan)
