"""``arreg sim survey`` and ``arreg sim collect``: the simulated lab's errors and a collection session.

The work is :mod:`arreg.app.simulated_lab`'s; this module parses, calls and prints.
"""
from __future__ import annotations

import json
import sys

import argparse

from arreg.app.commands.arg_types import count
from arreg.app.commands.outputs import output_file
from arreg.tracking.sim.orientation_profiles import ORIENTATION_PROFILES
from arreg.tracking.sim.orientation_region import OrientationRegion

REGION_HELP = ("only receiver orientations within RADIUS_DEG deg (geodesic) of CENTER, or with a leading '!' at least "
               "that far from it; CENTER is roll,pitch,yaw deg or 'level' (the receiver's axes along the "
               "transmitter's) or 'level-back' (yaw 180). Train on 'level:70' and test on '!level:110' and every "
               "test orientation is >= 40 deg from every training one; quote the '!' in a shell "
               "(default: unrestricted)")


def orientation_region(text: str) -> OrientationRegion:
    """``--orientation-region``: ``[!]CENTER:RADIUS_DEG`` as an OrientationRegion (an argparse type)."""
    try:
        return OrientationRegion.parse(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None

# A session is held in memory until its atomic write (14 readings, ~1.6 kB a sample: 20000 samples
# peaked at 180 MB in 9 s): 10**5 samples, eight times the paper's 12801, stays near 300 MB and a
# minute; a typo'd 10**20 is refused at parse time instead of running until memory runs out.
MAX_SESSION_SAMPLES = 100_000
MAX_SURVEY_POSES = 100_000  # the paper's test set is 720 poses; held in memory like a session


def sim_survey(args) -> int:
    from arreg.app.simulated_lab.error_survey import survey_lab

    survey = survey_lab(args.lab, args.poses, args.seed, args.session)
    print(json.dumps(survey.to_json(), indent=2) if args.json else "\n".join(survey.lines()))
    return 0


def sim_collect(args) -> int:
    output_file(args.output)  # before the session is simulated
    from arreg.app.simulated_lab.session_csv import collect_session_csv

    session = collect_session_csv(args.output, args.samples, lab=args.lab, seed=args.seed,
                                  first_sample=args.first_sample, orientations=args.orientations,
                                  show_progress=not args.quiet, region=args.orientation_region)
    if args.json:
        print(json.dumps(session.to_json()))
    else:
        print(session.line(), file=sys.stderr)
    return 0


def configure(sim) -> None:
    sim.description = "The physics-based simulated lab that stands in for the FOB, Faro arm and room."
    sub = sim.add_subparsers(dest="sim_command", metavar="SUBCOMMAND", required=True)
    survey = sub.add_parser("survey", help="print the lab's tracker errors beside the paper's",
                            description="Errors of the simulated FOB at random poses in the lab's survey region, by "
                                        "distance, its noise metrics, and orientation error over azimuth x elevation.")
    survey.add_argument("--lab", default="unc-lab", help="lab TOML path or name under assets/labs (default unc-lab)")
    survey.add_argument("--poses", type=count(1, MAX_SURVEY_POSES), default=720,
                        help=f"random poses, 1..{MAX_SURVEY_POSES} (default 720, the paper's test set size)")
    survey.add_argument("--seed", type=count(0), default=0, help="random seed (default 0)")
    survey.add_argument("--session", type=count(0, MAX_SESSION_SAMPLES), default=2000, metavar="N",
                        help=f"also simulate an N-sample collection session, 0..{MAX_SESSION_SAMPLES} samples "
                             "(default 2000; 0 skips it)")
    survey.add_argument("--json", action="store_true", help="print the results as JSON on stdout")
    survey.set_defaults(func=sim_survey)
    collect = sub.add_parser("collect", help="simulate a collection session into an interchange CSV",
                             description="A person collecting samples with the Faro arm in the simulated lab: 11 FOB "
                                         "and 3 Faro readings per sample, written as the interchange CSV.")
    collect.add_argument("--lab", default="unc-lab", help="lab TOML path or name (default unc-lab)")
    collect.add_argument("--samples", type=count(1, MAX_SESSION_SAMPLES), required=True,
                         help=f"number of samples, 1..{MAX_SESSION_SAMPLES} (held in memory until written)")
    collect.add_argument("--seed", type=count(0), default=0,
                         help="session seed; sample k depends only on (seed, k) (default 0)")
    collect.add_argument("--first-sample", type=count(0), default=0,
                         help="id of the first sample, to extend a session (default 0)")
    collect.add_argument("--orientations", choices=ORIENTATION_PROFILES, default="human",
                         help="receiver orientations: human (held level, any azimuth) or hmd (restricted to the head "
                              "rig's views of the board, outside-looking-in); default human")
    collect.add_argument("--orientation-region", dest="orientation_region", type=orientation_region,
                         metavar="[!]CENTER:RADIUS_DEG", help=REGION_HELP)
    collect.add_argument("-o", "--output", required=True, help="interchange CSV to write")
    collect.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    collect.add_argument("--quiet", "--no-progress", dest="quiet", action="store_true", help="no progress bar")
    collect.set_defaults(func=sim_collect)
