"""``arreg emulate fob``: a Flock of Birds on a pseudo-terminal, backed by the simulated lab;
``arreg emulate plus``: a PlusServer streaming an EM sensor and an optical marker over OpenIGTLink.

The work is :func:`arreg.tracking.fob.serve.serve_fob` and
:func:`arreg.tracking.sim.plus_server.serve_plus`; this module checks the options, turns
SIGINT/SIGTERM into the end of serving and prints where it serves and what went over it.
"""
from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
from pathlib import Path

from arreg.app.commands.arg_types import count, fraction, non_negative, positive, real
from arreg.calib.errors import InputError

MAX_BIRDS = 126  # super-expanded addressing's units (the addressing mode's own limit is checked too)
MAX_BAUD = 1_000_000  # above the Flock's fastest (115200): a typo beyond
MAX_GARBAGE_HZ = 10_000.0  # bursts per second; more is a stream of nothing but garbage
MAX_RATE_HZ = 1000.0  # StandInConfig's bound on a stream's rate
MAX_OFFSET_MS = 10_000.0
MAX_DWELL_S = 3600.0


def _window(text: str) -> tuple[float, float]:
    """``START:DURATION`` seconds as a pair, START >= 0, DURATION > 0 (an argparse type)."""
    start, sep, duration = text.partition(":")
    try:
        pair = (non_negative(start), positive(duration)) if sep else None
    except argparse.ArgumentTypeError:
        pair = None
    if pair is None:
        raise argparse.ArgumentTypeError(f"expected START:DURATION seconds (START >= 0, DURATION > 0), got {text!r}")
    return pair


def _numbers(count_: int, what: str):
    """An argparse type: ``count_`` comma-separated finite numbers."""
    number = real()

    def parse(text: str) -> list[float]:
        try:
            values = [number(v) for v in text.split(",")]
        except argparse.ArgumentTypeError:
            values = []
        if len(values) != count_:
            raise argparse.ArgumentTypeError(f"expected {count_} comma-separated {what}, got {text!r}")
        return values
    return parse


def _link(text: str) -> str:
    """``--link`` checked before the lab is loaded: a path where a symlink may be made (an old
    symlink there is replaced; anything else is refused)."""
    from arreg.app.commands.outputs import output_file

    link = Path(text)
    if link.is_symlink():  # a stale link of an earlier emulator: replaced
        if not os.access(link.parent, os.W_OK | os.X_OK):
            raise InputError(link, None, f"cannot write: folder {str(link.parent)!r} is not writable")
        return text
    output_file(link)  # a folder, a missing parent, a parent that is a file, no permission
    if link.exists():
        raise InputError(link, None, "exists and is not a symlink (only an emulator's old link is replaced)")
    return text


def _check_units(args) -> None:
    from arreg.tracking.fob.commands import MAX_ADDRESS

    units = args.birds + int(args.ert)
    if units > MAX_ADDRESS[args.addressing]:
        raise InputError(None, "--birds", f"{args.birds} birds{' and the ERT' if args.ert else ''} do not fit "
                                          f"{args.addressing} addressing (at most {MAX_ADDRESS[args.addressing]} units)")


def _ready(path: str, link, emulator) -> None:
    print(f"{path} -> {link.slave_name}", flush=True)
    units = ", ".join(f"{a}:{u.model_id}" for a, u in sorted(emulator.units.items()))
    print(f"emulating {units} at {emulator.measurement_rate_hz:.1f} Hz; Ctrl-C to stop", file=sys.stderr, flush=True)


def emulate_fob(args) -> int:
    _link(args.link)
    _check_units(args)
    from arreg.tracking.fob.serve import serve_fob

    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    s = serve_fob(args.link, stop, lab=args.lab, trajectory=args.trajectory, birds=args.birds, ert=args.ert,
                  baud=args.baud, addressing=args.addressing, seed=args.seed, drop=args.drop, corrupt=args.corrupt,
                  garbage_rate_hz=args.fault_garbage, stalls=args.stall or [], vanishings=args.fault_vanish or [],
                  on_ready=lambda link, emulator: _ready(args.link, link, emulator))
    print(f"stopped: {s.bytes_in} bytes in, {s.bytes_out} out, {s.bytes_dropped} dropped, "
          f"{s.garbage_bytes} garbage inserted, port vanished {s.vanished} time(s)", file=sys.stderr)
    return 0


def emulate_plus(args) -> int:
    volume, move = args.volume, args.move
    if move is not None and not 0 < move[0] <= move[1]:
        raise InputError(None, "--move", f"expected 0 < SHORTEST <= LONGEST seconds, got {move[0]:g},{move[1]:g}")
    if volume is not None and not all(lo < hi for lo, hi in zip(volume[:3], volume[3:])):
        raise InputError(None, "--volume", "expected each MIN below its MAX")
    from arreg.tracking.sim.plus_server import EM_DEVICE, OPTICAL_DEVICE, StandInConfig, serve_plus

    try:
        config = StandInConfig(seed=args.seed, em_rate_hz=args.em_rate, optical_rate_hz=args.optical_rate,
                               jitter=args.jitter, offset_s=args.offset_ms / 1000.0, dwell_s=args.dwell,
                               move_s=tuple(move) if move else (0.4, 0.9),
                               volume=(volume[:3], volume[3:]) if volume else None)
    except ValueError as exc:  # the options' types bound each value; this is what is left
        raise InputError(None, "emulator settings", str(exc)) from None
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())

    def ready(server) -> None:
        print(f"{server.url(EM_DEVICE)} {server.url(OPTICAL_DEVICE)}", flush=True)
        print(f"PlusServer stand-in on 127.0.0.1:{server.port} ({args.lab}; EM {args.em_rate:g} Hz, optical "
              f"{args.optical_rate:g} Hz, {OPTICAL_DEVICE} clock {args.offset_ms:+g} ms); streams start when a "
              f"client connects; Ctrl-C to stop", file=sys.stderr, flush=True)

    s = serve_plus(stop, args.lab, args.port, config, on_ready=ready)
    print(f"stopped after {s.duration_s:.1f} s: " + ", ".join(f"{n} {d}" for d, n in s.messages.items()),
          file=sys.stderr)
    return 0


def configure(emulate) -> None:
    emulate.description = "Emulate tracking hardware: a Flock of Birds on a pty, a PlusServer on loopback."
    sub = emulate.add_subparsers(dest="device", metavar="DEVICE", required=True)
    p = sub.add_parser("fob", help="Flock of Birds on a pty",
                       description="Create a pseudo-terminal behaving like a Flock of Birds, symlink LINK to it, "
                                   "and serve until SIGINT/SIGTERM (the link is removed on exit).")
    p.add_argument("--link", required=True,
                   help="symlink path to create, e.g. /tmp/fob (an old symlink there is replaced)")
    p.add_argument("--lab", default="unc-lab", help="lab TOML or name under assets/labs, or 'ideal' (default unc-lab)")
    p.add_argument("--birds", type=count(1, MAX_BIRDS), default=1,
                   help="number of sensors (birds), within what --addressing allows (default 1)")
    p.add_argument("--ert", action=argparse.BooleanOptionalAction, default=True,
                   help="Extended Range Transmitter with an ERC at address 1 (default on, as in the paper)")
    p.add_argument("--trajectory", default="head", help="head, still, or a CSV t,x,y,z,qw,qx,qy,qz (default head)")
    p.add_argument("--baud", type=count(0, MAX_BAUD), default=115200,
                   help="model this baud rate's byte time, bits per second; 0: none (default %(default)s)")
    p.add_argument("--addressing", default="normal", choices=("normal", "expanded", "super-expanded"),
                   help="the flock's addressing mode: up to 14, 30 or 126 units (default %(default)s)")
    p.add_argument("--seed", type=count(0), default=0, help="noise seed, an integer >= 0 (default 0)")
    p.add_argument("--drop", type=fraction, default=0.0,
                   help="fault: probability (fraction 0-1) of dropping each output byte (default 0)")
    p.add_argument("--corrupt", type=fraction, default=0.0,
                   help="fault: probability (fraction 0-1) of flipping a bit of each output byte (default 0)")
    p.add_argument("--stall", type=_window, action="append", metavar="START:DURATION",
                   help="fault: send nothing in this window, s (repeatable; default none)")
    p.add_argument("--fault-garbage", type=real(0.0, MAX_GARBAGE_HZ), default=0.0, metavar="RATE",
                   help="fault: bursts of 1-32 random bytes per second (Hz), inserted anywhere in the output "
                        "(default 0)")
    p.add_argument("--fault-vanish", type=_window, action="append", metavar="AT:DURATION",
                   help="fault: the port disappears at AT s for DURATION s, then a new one appears at --link "
                        "(repeatable; default none)")
    p.set_defaults(func=emulate_fob)
    q = sub.add_parser("plus", help="PlusServer streaming an EM sensor and an optical marker over OpenIGTLink",
                       description="Serve EMSensorToTracker (the lab's EM readings of the receiver) and MarkerToTracker "
                                   "(an optical marker on the same body) as OpenIGTLink TRANSFORM messages (mm) on "
                                   "127.0.0.1, while a simulated person carries the body between stations and holds "
                                   "it still at each; until SIGINT/SIGTERM. Prints the two igtl:// URLs on stdout.")
    q.add_argument("--port", type=count(0, 65535), default=18944,
                   help="TCP port number, 0-65535 (default 18944, PlusServer's; 0: any free one)")
    q.add_argument("--lab", default="unc-lab", help="lab TOML or name under assets/labs (default unc-lab)")
    q.add_argument("--offset-ms", dest="offset_ms", type=real(-MAX_OFFSET_MS, MAX_OFFSET_MS), default=0.0,
                   help=f"the optical stream's clock stamps this many ms late, within +-{MAX_OFFSET_MS:g} (default 0)")
    q.add_argument("--seed", type=count(0), default=0, help="stations and noise seed, an integer >= 0 (default 0)")
    q.add_argument("--em-rate", dest="em_rate", type=real(0, MAX_RATE_HZ, open_minimum=True), default=80.0,
                   help=f"EM rate, Hz, up to {MAX_RATE_HZ:g} (default 80)")
    q.add_argument("--optical-rate", dest="optical_rate", type=real(0, MAX_RATE_HZ, open_minimum=True), default=60.0,
                   help=f"optical rate, Hz, up to {MAX_RATE_HZ:g} (default 60)")
    q.add_argument("--jitter", type=real(0.0, 1.0, open_maximum=True), default=0.2,
                   help="each period uniform in (1 +- jitter)/rate; a fraction of the period, 0 to <1 (default 0.2)")
    q.add_argument("--dwell", type=real(0, MAX_DWELL_S, open_minimum=True), default=0.6,
                   help="seconds held still at each station, s (default 0.6)")
    q.add_argument("--move", type=_numbers(2, "seconds"), metavar="SHORTEST,LONGEST",
                   help="shortest,longest seconds of a move between stations (default 0.4,0.9)")
    q.add_argument("--volume", type=_numbers(6, "metres"), metavar="MINX,...,MAXZ",
                   help="stations' box MINX,MINY,MINZ,MAXX,MAXY,MAXZ metres, transmitter frame "
                        "(default the lab's [volume])")
    q.set_defaults(func=emulate_plus)
