"""``arreg import unc|ndi``: other tools' recordings to the interchange CSV.

The work is :mod:`arreg.calib.importers.conversion`'s; this module parses, calls and prints.
"""
from __future__ import annotations

import json

from arreg.app.commands.arg_types import count
from arreg.app.commands.outputs import output_file

# readings per sample: MagTrack writes 11 + 3; 1000 is far past any recording's and keeps a typo
# from making one enormous record size
MAX_READINGS = 1000


def _print(recording, as_json: bool) -> int:
    print(json.dumps(recording.to_json()) if as_json else recording.line())
    return 0


def run_unc(args) -> int:
    output_file(args.output)  # before the recording is read
    from arreg.calib.importers.conversion import import_unc

    return _print(import_unc(args.input, args.aux, args.output, args.tracker_readings, args.truth_readings), args.json)


def run_ndi(args) -> int:
    output_file(args.output)
    if args.tracker_port == args.truth_port:
        from arreg.calib.errors import InputError

        raise InputError(None, "--tracker-port/--truth-port", f"must differ, both are {args.tracker_port}")
    from arreg.calib.importers.conversion import import_ndi

    return _print(import_ndi(args.input, args.output, args.tracker_port, args.truth_port, args.aux,
                             args.rows_per_sample), args.json)


def configure(p) -> None:
    p.description = ("Convert other tools' recordings of paired tracker/truth readings to the "
                     "interchange CSV (metres, transmitter frame, w-first quaternions).")
    sub = p.add_subparsers(dest="format", metavar="FORMAT", required=True)
    unc = sub.add_parser("unc", help="UNC MagTrack binary (11 FOB + 3 Faro readings per sample)",
                         description="Records of big-endian float64: per sample N FOB readings (receiver2transmitter), "
                                     "M Faro readings (tip2base), then elapsed seconds; a reading is x y z qx qy qz qw "
                                     "in metres. The Faro readings are closed with --aux.")
    unc.add_argument("input", metavar="FILE", help="UNC MagTrack binary recording")
    unc.add_argument("--aux", required=True, help="auxiliary transforms JSON (receiver2tip, base2transmitter)")
    unc.add_argument("--tracker-readings", dest="tracker_readings", type=count(1, MAX_READINGS), default=11,
                     help="FOB readings per sample in the recording (default %(default)s)")
    unc.add_argument("--truth-readings", dest="truth_readings", type=count(1, MAX_READINGS), default=3,
                     help="Faro readings per sample in the recording (default %(default)s)")
    unc.set_defaults(func=run_unc)
    ndi = sub.add_parser("ndi", help="NDI Track TSV export (per port: Frame, Face, State, Q0..Qz, Tx..Tz, Error)",
                         description="Tab-separated NDI Track export, millimetres, Q0 scalar. One port is the tracker, "
                                     "another the truth (closed with --aux, identity by default).")
    ndi.add_argument("input", metavar="FILE.tsv", help="NDI Track TSV export")
    ndi.add_argument("--tracker-port", dest="tracker_port", type=count(1), default=1,
                     help="port number of the tracker's tool, the Port No. column (default %(default)s)")
    ndi.add_argument("--truth-port", dest="truth_port", type=count(1), default=2,
                     help="port number of the truth tool, the Port No. column (default %(default)s)")
    ndi.add_argument("--rows-per-sample", dest="rows_per_sample", type=count(1, MAX_READINGS), default=1,
                     help="consecutive rows grouped into one sample (default %(default)s)")
    ndi.add_argument("--aux", help="auxiliary transforms JSON for the truth port")
    ndi.set_defaults(func=run_ndi)
    for q in (unc, ndi):
        q.add_argument("-o", "--output", required=True, help="output interchange CSV")
        q.add_argument("--json", action="store_true", help="print the summary as JSON")
