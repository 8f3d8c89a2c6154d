"""``arreg emulate fob``: a Flock of Birds on a pseudo-terminal, backed by the simulated lab."""
from __future__ import annotations

import argparse
import signal
import sys
import threading

import numpy as np

from arreg.calib.errors import InputError
from arreg.tracking.fob.emulator import FobEmulator
from arreg.tracking.fob.faults import Faults
from arreg.tracking.fob.pty_link import PtyLink
from arreg.tracking.fob.pose_sources import TrajectorySource, load_lab
from arreg.tracking.fob.trajectory import load_trajectory
from arreg.tracking.fob.units import EmulatorConfig


def _build(args) -> FobEmulator:
    try:
        config = EmulatorConfig(birds=args.birds, ert=args.ert, baud=args.baud or None, addressing=args.addressing)
        faults = Faults(drop_prob=args.drop, corrupt_prob=args.corrupt, seed=args.seed,
                        garbage_rate_hz=args.fault_garbage)
    except ValueError as exc:
        raise InputError(None, "options", str(exc)) from None
    for start, duration in _windows(args.stall, "--stall"):
        faults.stall(start, duration)
    try:
        lab = load_lab(args.lab)
    except (OSError, ImportError) as exc:
        raise InputError(args.lab, None, f"cannot load the simulated lab ({exc})") from None
    source = TrajectorySource(load_trajectory(args.trajectory), lab, np.random.default_rng(args.seed))
    return FobEmulator(source, config, faults)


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


def emulate_fob(args) -> int:
    vanishings = _windows(args.fault_vanish, "--fault-vanish")
    emulator = _build(args)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    try:
        link = PtyLink(emulator, args.link)
    except (OSError, FileExistsError) as exc:
        raise InputError(args.link, None, f"cannot create the link ({exc})") from None
    for at, duration in vanishings:
        link.vanish(at, duration)
    with link:
        print(f"{args.link} -> {link.slave_name}", flush=True)
        units = ", ".join(f"{a}:{u.model_id}" for a, u in sorted(emulator.units.items()))
        print(f"emulating {units} at {emulator.measurement_rate_hz:.1f} Hz; Ctrl-C to stop", file=sys.stderr, flush=True)
        link.serve(stop)
    print(f"stopped: {link.bytes_in} bytes in, {link.bytes_out} out, {link.bytes_dropped} dropped, "
          f"{emulator.faults.garbage_bytes} garbage inserted, port vanished {link.vanished_count} time(s)",
          file=sys.stderr)
    return 0


def configure(parser) -> None:
    emulate = parser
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
