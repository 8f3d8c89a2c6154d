"""``arreg emulate fob``: a Flock of Birds on a pseudo-terminal, backed by the simulated lab.

The work is :func:`arreg.tracking.fob.serve.serve_fob`; this module checks the fault windows,
turns SIGINT/SIGTERM into the end of serving and prints the link and what went over it.
"""
from __future__ import annotations

import argparse
import signal
import sys
import threading

from arreg.calib.errors import InputError


def _windows(specs, option: str) -> list[tuple[float, float]]:
    """``START:DURATION`` strings (seconds) as pairs; a one-line InputError otherwise."""
    out = []
    for spec in specs or []:
        start, _, duration = spec.partition(":")
        try:
            pair = (float(start), float(duration))
        except ValueError:
            pair = (0.0, -1.0)
        if pair[1] <= 0:
            raise InputError(None, option, f"expected START:DURATION seconds (DURATION > 0), got {spec!r}")
        out.append(pair)
    return out


def _ready(path: str, link, emulator) -> None:
    print(f"{path} -> {link.slave_name}", flush=True)
    units = ", ".join(f"{a}:{u.model_id}" for a, u in sorted(emulator.units.items()))
    print(f"emulating {units} at {emulator.measurement_rate_hz:.1f} Hz; Ctrl-C to stop", file=sys.stderr, flush=True)


def emulate_fob(args) -> int:
    vanishings = _windows(args.fault_vanish, "--fault-vanish")
    stalls = _windows(args.stall, "--stall")
    from arreg.tracking.fob.serve import serve_fob

    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    s = serve_fob(args.link, stop, lab=args.lab, trajectory=args.trajectory, birds=args.birds, ert=args.ert,
                  baud=args.baud, addressing=args.addressing, seed=args.seed, drop=args.drop, corrupt=args.corrupt,
                  garbage_rate_hz=args.fault_garbage, stalls=stalls, vanishings=vanishings,
                  on_ready=lambda link, emulator: _ready(args.link, link, emulator))
    print(f"stopped: {s.bytes_in} bytes in, {s.bytes_out} out, {s.bytes_dropped} dropped, "
          f"{s.garbage_bytes} garbage inserted, port vanished {s.vanished} time(s)", file=sys.stderr)
    return 0


def configure(emulate) -> None:
    emulate.description = "Emulate tracking hardware for hosts that expect a serial port."
    sub = emulate.add_subparsers(dest="device", metavar="DEVICE", required=True)
    p = sub.add_parser("fob", help="Flock of Birds on a pty",
                       description="Create a pseudo-terminal behaving like a Flock of Birds, symlink LINK to it, "
                                   "and serve until SIGINT/SIGTERM (the link is removed on exit).")
    p.add_argument("--link", required=True, help="symlink path to create, e.g. /tmp/fob")
    p.add_argument("--lab", default="unc-lab", help="lab TOML or name under assets/labs, or 'ideal' (default unc-lab)")
    p.add_argument("--birds", type=int, default=1, help="number of sensors (default 1)")
    p.add_argument("--ert", action=argparse.BooleanOptionalAction, default=True,
                   help="Extended Range Transmitter with an ERC at address 1 (default on, as in the paper)")
    p.add_argument("--trajectory", default="head", help="head, still, or a CSV t,x,y,z,qw,qx,qy,qz (default head)")
    p.add_argument("--baud", type=int, default=115200, help="model this baud rate's byte time; 0: none")
    p.add_argument("--addressing", default="normal", choices=("normal", "expanded", "super-expanded"))
    p.add_argument("--seed", type=int, default=0, help="noise seed")
    p.add_argument("--drop", type=float, default=0.0, help="fault: probability of dropping each output byte")
    p.add_argument("--corrupt", type=float, default=0.0, help="fault: probability of flipping a bit of each output byte")
    p.add_argument("--stall", action="append", metavar="START:DURATION", help="fault: send nothing in this window (s)")
    p.add_argument("--fault-garbage", type=float, default=0.0, metavar="RATE",
                   help="fault: bursts of 1-32 random bytes per second, inserted anywhere in the output")
    p.add_argument("--fault-vanish", action="append", metavar="AT:DURATION",
                   help="fault: the port disappears at AT s for DURATION s, then a new one appears at --link")
    p.set_defaults(func=emulate_fob)
