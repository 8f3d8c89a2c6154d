"""``arreg tracker stream|record --port P``: read any tracker, whatever the device.

``--port`` is what :func:`arreg.tracking.tracker_port.open_tracker` opens: a Flock of Birds
(serial device, pty link, pyserial URL, ``sim://LAB?...``; detected and configured as ``arreg
fob stream`` does with its defaults; ``arreg fob`` has the FOB's own options) or
``igtl://HOST:PORT/DEVICE[?units=m]``, one device of an OpenIGTLink server such as
PlusServer or 3D Slicer. The JSON lines and the tracker log are those of ``arreg fob
stream|record``; readings that carry the sender's stamp (OpenIGTLink) add ``t_sender_s`` to
each line and a ``t_sender_s`` column to the log (``tracking/fob/log.py``).

This module parses, calls the library and prints; :func:`print_readings` and
:func:`print_recording` are also ``arreg fob``'s.
"""
from __future__ import annotations

import json
import math
import signal
import sys

from arreg.app.commands.arg_types import count, positive
from arreg.app.commands.outputs import output_file


def sigterm_as_interrupt() -> None:
    def handler(signum, frame):
        raise KeyboardInterrupt
    signal.signal(signal.SIGTERM, handler)


def fail(exc) -> int:
    print(f"arreg: error: {exc}", file=sys.stderr)
    return 1


def print_readings(batch, as_json: bool) -> None:
    """One line per reading of ``batch`` (a JSON object with ``as_json``)."""
    stamps = [None] * len(batch) if batch.t_sender_s is None else batch.t_sender_s.tolist()
    for t, bird, p, q, ts in zip(batch.t_host_s.tolist(), batch.bird.tolist(), batch.position_m.tolist(),
                                 batch.quat_wxyz.tolist(), stamps):
        if as_json:
            line = {"t": round(t, 6), "bird": bird, "position_m": [round(v, 6) for v in p],
                    "quaternion_wxyz": [round(v, 7) for v in q]}
            if batch.t_sender_s is not None:
                line["t_sender_s"] = None if math.isnan(ts) else round(ts, 6)
            print(json.dumps(line), flush=True)
        else:
            sent = "" if ts is None or math.isnan(ts) else f"  sent {ts:.4f}"
            print(f"{t:12.4f}  bird {bird:>2}  pos [{p[0]:+.4f} {p[1]:+.4f} {p[2]:+.4f}] m  "
                  f"q [{q[0]:+.4f} {q[1]:+.4f} {q[2]:+.4f} {q[3]:+.4f}]{sent}", flush=True)


def print_recording(summary, output: str, as_json: bool) -> int:
    """Print :func:`~arreg.tracking.fob.log.record_log`'s summary; 1 when the device failed."""
    s = summary
    events = ", ".join(f"{e['kind']} at {e['t_s']:.1f} s" for e in s.events) or "no recovery events"
    dropped = sum(s.dropped.values()) if s.dropped else 0
    print(json.dumps(s.to_json()) if as_json else f"wrote {s.rows} readings to {output} "
          f"({s.resyncs} resyncs, {s.reinitialisations} re-initialisations, {dropped} dropped; {events})")
    if s.error is not None:
        return fail(f"recording stopped after {s.rows} readings (kept in {output}): {s.error}")
    return 0


def _open(args):
    from arreg.tracking.tracker_port import open_tracker

    return open_tracker(args.port, timeout_s=args.timeout)


def stream(args) -> int:
    return stream_readings(_open, args)


def record(args) -> int:
    return record_readings(_open, args)


def stream_readings(open_tracker, args) -> int:
    """Print ``args.count`` readings of the tracker ``open_tracker(args)`` opens (``arreg fob
    stream`` passes its FOB opener); a device failure is one line and exit 1."""
    from arreg.tracking.tracker_port import TrackerError

    sigterm_as_interrupt()
    try:
        with open_tracker(args) as tracker:
            for batch in tracker.readings(args.count):
                print_readings(batch, args.json)
    except TrackerError as exc:
        return fail(exc)
    except KeyboardInterrupt:
        pass
    return 0


def record_readings(open_tracker, args) -> int:
    """Record ``args.count`` readings (until Ctrl-C / SIGTERM without) of the tracker
    ``open_tracker(args)`` opens into the log ``args.output``; what was read is kept on a failure.
    The output is checked before the tracker is opened: a wrong ``-o`` never costs a session."""
    output_file(args.output)
    from arreg.app.progress import progress
    from arreg.tracking.fob.log import record_log
    from arreg.tracking.tracker_port import TrackerError

    sigterm_as_interrupt()
    try:
        with open_tracker(args) as tracker, progress(disable=args.count is None) as bar:
            task = bar.add_task("record", total=args.count, status="", unit="readings")
            summary = record_log(tracker, args.output, args.count, args.port,
                                 on_readings=lambda b: bar.advance(task, len(b)))
    except TrackerError as exc:
        return fail(exc)
    return print_recording(summary, args.output, args.json)


def _common(p) -> None:
    p.add_argument("--port", required=True,
                   help="igtl://HOST:PORT/DEVICE[?units=m] (OpenIGTLink, e.g. PlusServer), or a Flock of Birds: "
                        "serial device, pty link, pyserial URL or sim://LAB?birds=N&ert=1")
    p.add_argument("--timeout", type=positive, default=None,
                   help="OpenIGTLink: seconds for the connection and the device's first message, s "
                        "(default: the URL's timeout=, else 5)")
    p.add_argument("--count", type=count(1), default=None,
                   help="stop after K readings, K >= 1 (default: until Ctrl-C)")


def configure(tracker) -> None:
    tracker.description = ("Read any tracker: an OpenIGTLink device (igtl://), a Flock of Birds or its emulator. "
                           "Readings are receiver2transmitter, metres, quaternion w,x,y,z.")
    sub = tracker.add_subparsers(dest="tracker_command", metavar="ACTION", required=True)
    p = sub.add_parser("stream", help="print readings", description="Stream readings; --json prints one JSON "
                       "object per line.")
    _common(p)
    p.add_argument("--json", action="store_true",
                   help='JSON lines {"t", "bird", "position_m", "quaternion_wxyz"[, "t_sender_s"]}')
    p.set_defaults(func=stream)
    p = sub.add_parser("record", help="write a timestamped tracker log",
                       description="Stream into a tracker log (tracking/fob/log.py documents the format); "
                                   "written atomically when recording ends (--count, Ctrl-C or SIGTERM).")
    _common(p)
    p.add_argument("-o", "--output", required=True, help="log file to write")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=record)
