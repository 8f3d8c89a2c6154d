"""``arreg serve --port P --model M.npz``: correction as a live service.

Every reading of the tracker ``--port`` names (a Flock of Birds, ``sim://LAB``, ``igtl://``)
is corrected as it arrives and served over OpenIGTLink (3D Slicer's OpenIGTLinkIF connects as
a client) and, with ``--fob-link``, through a pseudo-terminal that speaks the Flock of Birds
protocol (``vrpn_Tracker_Flock`` or any FOB program reads it unmodified). The library is
:mod:`arreg.app.serve.service`; this module parses, calls it and prints.
"""
from __future__ import annotations

import argparse
import json
import signal
import sys

from arreg.app.commands.arg_types import positive
from arreg.app.commands.outputs import output_file

DEFAULT_IGTL = "127.0.0.1:18944"


def igtl_address(text: str) -> tuple[str, int]:
    """``[HOST:]PORT`` -> (host, port); the host defaults to 127.0.0.1 (loopback)."""
    host, sep, port = text.rpartition(":")
    host = host.strip("[]") if sep else "127.0.0.1"
    try:
        number = int(port)
    except ValueError:
        number = -1
    if not 0 <= number <= 65535 or (sep and not host):
        raise argparse.ArgumentTypeError(f"expected [HOST:]PORT (e.g. 18944 or 0.0.0.0:18944), not {text!r}")
    return host, number


def run(args) -> int:
    if args.fob_link is not None:  # the one path written: checked before the model is read or the port opened
        from arreg.tracking.fob.proxy import check_link_path

        if not check_link_path(args.fob_link):  # a stale link of a killed service is fine; anything else is refused
            output_file(args.fob_link)
    from arreg.app.serve.service import ServeOptions, serve
    from arreg.app.serve.status import status_json_line

    def sigterm(signum, frame):
        raise KeyboardInterrupt
    signal.signal(signal.SIGTERM, sigterm)

    host, port = args.igtl
    options = ServeOptions(port=args.port, model=args.model, igtl_host=host, igtl_port=port,
                           fob_link=args.fob_link, name=args.name, force=args.force,
                           receiver_serial=args.receiver_serial, duration_s=args.duration,
                           outside=args.outside, timeout_s=args.timeout,
                           wait_idle=args.wait_idle)

    def on_status(status) -> None:
        print(status_json_line(status) if args.json else status.line(), file=sys.stderr, flush=True)

    def note(line: str) -> None:
        print(json.dumps({"note": line}) if args.json else f"arreg serve: {line}", file=sys.stderr, flush=True)

    summary = serve(options, on_status=on_status, note=note)
    print(json.dumps(summary.to_json(), sort_keys=True) if args.json else summary.line(), flush=True)
    if summary.error is not None:
        print(f"arreg: error: the source failed: {summary.error}", file=sys.stderr)
        return 1
    return 0


def configure(p) -> None:
    p.description = (
        "Correct each reading of a tracker as it arrives and serve it live: OpenIGTLink TRANSFORM messages NAME "
        "(corrected) and NAMERaw (as read), millimetres, stamped with the reading's acquisition time (any number of "
        "clients, e.g. 3D Slicer's OpenIGTLinkIF as a client of localhost:18944), and with --fob-link a "
        "pseudo-terminal speaking the Flock of Birds protocol with the corrected poses (vrpn_Tracker_Flock). "
        "One status line a second on stderr; Ctrl-C or SIGTERM stops (exit 0) with a summary.")
    p.add_argument("--port", required=True,
                   help="the tracker: a Flock of Birds (serial device, pty link, pyserial URL), sim://LAB?birds=N "
                        "(paced to real time) or igtl://HOST:PORT/DEVICE")
    p.add_argument("--model", required=True, help="correction model file (.npz, any method, from arreg lut build)")
    p.add_argument("--igtl", type=igtl_address, default=igtl_address(DEFAULT_IGTL), metavar="[HOST:]PORT",
                   help=f"where the OpenIGTLink server listens (default {DEFAULT_IGTL}, this computer only; "
                        "OpenIGTLink has no authentication or encryption, so another host such as 0.0.0.0 is said on "
                        "stderr)")
    p.add_argument("--fob-link", default=None, metavar="PATH",
                   help="also serve the corrected poses on a Flock of Birds pseudo-terminal linked at PATH "
                        "(a stale link of a killed service is replaced)")
    p.add_argument("--name", default=None,
                   help="OpenIGTLink device name of the corrected transform; NAMERaw carries the raw one. "
                        "Default ReceiverToTracker: OpenIGTLink names hold 20 bytes, so NAME has at most 17 "
                        "(issue 14's ReceiverToTransmitter is 21 bytes and cannot be sent). Several birds: put "
                        "{bird} (its address) in the name, default Bird{bird}ToTracker")
    p.add_argument("--force", action="store_true",
                   help="serve a model built for another receiver serial than the source's (refused otherwise)")
    p.add_argument("--receiver-serial", default=None, metavar="S",
                   help="the source's receiver serial, checked against the model's (known by itself for sim://LAB)")
    p.add_argument("--outside", choices=("raw", "correct"), default="raw",
                   help="a reading outside the model's support: serve it as read under NAME too (raw, the default; "
                        "counted in the status) or the model's extrapolation (correct)")
    p.add_argument("--timeout", type=positive, default=None,
                   help="igtl:// source: seconds for the connection and the first reading, s (default 5)")
    p.add_argument("--duration", type=positive, default=None, metavar="S",
                   help="stop after S seconds, s (default: until Ctrl-C or SIGTERM)")
    p.add_argument("--wait-idle", action="store_true",
                   help="a Flock of Birds source: confirm every record by the idle line after it (+0.3 ms a "
                        "reading) instead of accepting a complete, plausible record at once while the stream is "
                        "in sync (default; a byte inserted inside a record then passes in 0.1-2 %% of cases)")
    p.add_argument("--json", action="store_true",
                   help="status as JSON lines on stderr, the summary as one JSON object on stdout")
    p.set_defaults(func=run)
