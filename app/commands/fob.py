"""``arreg fob info|stream|record``: talk to a Flock of Birds (or its emulator).

``--port`` takes a device path (``/dev/ttyUSB0``), a pty symlink made by
``arreg emulate fob``, a pyserial URL (``rfc2217://host:port``) or ``sim://LAB?birds=N&ert=1``
for the in-process emulator (see :mod:`arreg.tracking.fob.transport`).

Nothing about the hardware has to be given: :mod:`arreg.tracking.fob.detect` asks the unit for
its address, model id and flock status before configuring (``6DERC`` means an ERT
system; the sensors listed are the birds) and measures the wait after AUTO-CONFIG by
polling the flock status, so ``arreg fob info --port P`` works against a standalone bird,
a flock, an ERT flock, or ``arreg emulate fob --link P`` alike. ``--birds``, ``--ert/--no-ert``
and ``--autoconfig-wait`` override the detection.

The work is the driver's (:mod:`arreg.tracking.fob.driver`) and
:func:`arreg.tracking.fob.log.record_log`; this module parses, calls them and prints (with
``arreg tracker``'s printing, :mod:`arreg.app.commands.tracker`, which reads any tracker).
"""
from __future__ import annotations

import argparse
import json

from arreg.app.commands.arg_types import count, real
from arreg.app.commands.tracker import fail as _fail
from arreg.app.commands.tracker import record_readings, stream_readings

# arreg.tracking.fob.commands.MAX_ADDRESS and HEMISPHERES, here so that --help and a wrong value
# cost no driver import (tests/app/commands/test_fob.py keeps them equal)
MAX_BIRDS = 126  # super-expanded addressing; the detected addressing may allow fewer (14 normal, 30 expanded)
HEMISPHERE_NAMES = ("forward", "aft", "upper", "lower", "left", "right")
BAUD_RATES = (2400, 4800, 9600, 19200, 38400, 57600, 115200)  # the FOB's dip-switch rates
MAX_AUTOCONFIG_WAIT_S = 60.0  # the manual's wait is 0.6 s; the measured one gives up at 10 s


def _port_options(p) -> None:
    p.add_argument("--port", required=True, help="serial device, pty link, pyserial URL or sim://LAB?birds=N&ert=1")
    p.add_argument("--birds", type=count(1, MAX_BIRDS), default=None,
                   help="number of sensors, birds (default: the sensors the flock status lists)")
    p.add_argument("--ert", action=argparse.BooleanOptionalAction, default=None,
                   help="Extended Range Transmitter behind an ERC at address 1 (default: detected from the model id)")
    p.add_argument("--baud", type=int, choices=BAUD_RATES, default=115200, metavar="RATE",
                   help="serial line rate, bits per second: " + ", ".join(map(str, BAUD_RATES)) +
                        " (default %(default)s)")
    p.add_argument("--hemisphere", choices=HEMISPHERE_NAMES, default="lower",
                   help="the transmitter hemisphere the receiver stays in (default %(default)s)")
    p.add_argument("--quaternion", choices=("conjugate", "as-is"), default="conjugate",
                   help="read the device quaternion conjugated (default; gives receiver2transmitter) or as-is (VRPN)")
    p.add_argument("--no-rts", action="store_true", help="skip the RTS reset pulse")
    p.add_argument("--autoconfig-wait", type=real(0.0, MAX_AUTOCONFIG_WAIT_S, open_minimum=True), default=None,
                   help=f"seconds to wait after AUTO-CONFIG, s (at most {MAX_AUTOCONFIG_WAIT_S:g}; default: measured "
                        "by polling the flock status, 0.6 s minimum, 10 s bound)")


def _driver(args):
    """Detect what is on the port (ERT, birds, addressing), then configure and initialise it."""
    from arreg.calib.errors import InputError
    from arreg.tracking.fob.detect import open_detected
    from arreg.tracking.fob.records import Format

    try:
        return open_detected(args.port, birds=args.birds, ert=args.ert, autoconfig_wait=args.autoconfig_wait,
                             baud=args.baud, hemisphere=args.hemisphere, quaternion=args.quaternion,
                             rts_reset=not args.no_rts, format=Format.POSITION_QUATERNION)
    except InputError:
        raise  # a port that cannot be opened (InputError is a ValueError): it names the port itself
    except ValueError as exc:
        # what is left after argparse's checks: the birds (and ERT) the detected flock cannot take
        raise InputError(None, "--birds/--ert", str(exc)) from None


def info(args) -> int:
    from arreg.tracking.fob.driver import FobError

    try:
        with _driver(args) as fob:
            result = fob.info()
    except FobError as exc:
        return _fail(exc)
    if args.json:
        print(json.dumps(result.to_json()))
        return 0
    for u in result.units:
        s = u["status"]
        print(f"address {u['address']:>2}  {u['model_id']:<8} rev {u['revision']}  crystal {u['crystal_mhz']} MHz  "
              f"{u['measurement_rate_hz']:.1f} Hz  {'master ' if s['master'] else ''}"
              f"{'running' if s['running'] else 'stopped'}  format {s['format']}  error {u['error_code']} ({u['error']})")
    for f in result.flock:
        print(f"flock unit {f.address:>2}: accessible={f.accessible} running={f.running} sensor={f.has_sensor} "
              f"ert={f.ert} transmitters={f.transmitters:#x}")
    return 0


def stream(args) -> int:
    return stream_readings(_driver, args)


def record(args) -> int:
    return record_readings(_driver, args)


def configure(fob) -> None:
    fob.description = "Read an Ascension Flock of Birds (or its emulator) over RS-232."
    sub = fob.add_subparsers(dest="fob_command", metavar="ACTION", required=True)
    p = sub.add_parser("info", help="model id, firmware, status, flock configuration",
                       description="Initialise the flock and print what EXAMINE reports for every unit.")
    _port_options(p)
    p.add_argument("--json", action="store_true", help="machine-readable JSON on stdout")
    p.set_defaults(func=info)
    p = sub.add_parser("stream", help="print readings", description="Stream receiver2transmitter readings "
                       "(metres, quaternion w,x,y,z); --json prints one JSON object per line.")
    _port_options(p)
    p.add_argument("--count", type=count(1), default=None, help="stop after K readings, K >= 1 (default: until Ctrl-C)")
    p.add_argument("--json", action="store_true", help='JSON lines {"t", "bird", "position_m", "quaternion_wxyz"}')
    p.set_defaults(func=stream)
    p = sub.add_parser("record", help="write a timestamped tracker log",
                       description="Stream into a tracker log (tracking/fob/log.py documents the format); "
                                   "written atomically when recording ends (--count, Ctrl-C or SIGTERM).")
    _port_options(p)
    p.add_argument("-o", "--output", required=True, help="log file to write")
    p.add_argument("--count", type=count(1), default=None, help="stop after K readings, K >= 1 (default: until Ctrl-C)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=record)
