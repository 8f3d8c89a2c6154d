"""``arreg emulate fob``: a Flock of Birds on a pseudo-terminal, backed by the simulated lab;
``arreg emulate plus``: a PlusServer streaming an EM sensor and an optical marker over OpenIGTLink.

The work is :func:`arreg.tracking.fob.serve.serve_fob` and
:func:`arreg.tracking.sim.plus_server.serve_plus`; this module checks the options, turns
SIGINT/SIGTERM into the end of serving and prints where it serves and what went over it.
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


def _numbers(text: str | None, count: int, option: str) -> list[float] | None:
    if text is None:
        return None
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != count:
        raise InputError(None, option, f"expected {count} comma-separated numbers, got {text!r}")
    return values


def emulate_plus(args) -> int:
    volume = _numbers(args.volume, 6, "--volume")
    move = _numbers(args.move, 2, "--move")
    if not 0 <= args.port <= 65535:
        raise InputError(None, "--port", f"expected 0..65535, got {args.port}")
    from arreg.tracking.sim.plus_server import EM_DEVICE, OPTICAL_DEVICE, StandInConfig, serve_plus

    try:
        config = StandInConfig(seed=args.seed, em_rate_hz=args.em_rate, optical_rate_hz=args.optical_rate,
                               jitter=args.jitter, offset_s=args.offset_ms / 1000.0, dwell_s=args.dwell,
                               move_s=tuple(move) if move else (0.4, 0.9),
                               volume=(volume[:3], volume[3:]) if volume else None)
    except ValueError as exc:
        raise InputError(None, "options", str(exc)) from None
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
    q = sub.add_parser("plus", help="PlusServer streaming an EM sensor and an optical marker over OpenIGTLink",
                       description="Serve EMSensorToTracker (the lab's EM readings of the receiver) and MarkerToTracker "
                                   "(an optical marker on the same body) as OpenIGTLink TRANSFORM messages (mm) on "
                                   "127.0.0.1, while a simulated person carries the body between stations and holds "
                                   "it still at each; until SIGINT/SIGTERM. Prints the two igtl:// URLs on stdout.")
    q.add_argument("--port", type=int, default=18944, help="TCP port (default 18944, PlusServer's; 0: any free one)")
    q.add_argument("--lab", default="unc-lab", help="lab TOML or name under assets/labs (default unc-lab)")
    q.add_argument("--offset-ms", dest="offset_ms", type=float, default=0.0,
                   help="the optical stream's clock stamps this many ms late (default 0)")
    q.add_argument("--seed", type=int, default=0, help="stations and noise seed (0)")
    q.add_argument("--em-rate", dest="em_rate", type=float, default=80.0, help="EM rate, Hz (80)")
    q.add_argument("--optical-rate", dest="optical_rate", type=float, default=60.0, help="optical rate, Hz (60)")
    q.add_argument("--jitter", type=float, default=0.2, help="each period uniform in (1 +- jitter)/rate (0.2)")
    q.add_argument("--dwell", type=float, default=0.6, help="seconds held still at each station (0.6)")
    q.add_argument("--move", help="shortest,longest seconds of a move between stations (0.4,0.9)")
    q.add_argument("--volume", help="stations' box MINX,MINY,MINZ,MAXX,MAXY,MAXZ metres, transmitter frame "
                                    "(default the lab's [volume])")
    q.set_defaults(func=emulate_plus)
