"""``arreg``: the command line.

Each sub-command is one module in :mod:`arreg.app.commands` that defines
``configure(parser)`` (its description and arguments, each with ``func``, the function that
parses, calls the library and prints). :data:`COMMANDS` names them with their one-line help;
only the module of the command being run is imported, so ``arreg --help``, ``arreg CMD
--help`` and argument errors cost an interpreter start-up, not numpy, scipy, OpenCV and numba.
Adding a command is adding a module and a line here.
"""
from __future__ import annotations

import argparse
import importlib
import os
import shlex
import sys

from arreg.calib.errors import InputError

# name: (module in arreg.app.commands, one-line help shown by `arreg --help`)
COMMANDS = {
    "board": ("board", "print the calibration board at 1:1 scale (PDF, SVG, PNG)"),
    "calibrate": ("calibrate", "calibrate the camera: intrinsics and head-to-camera"),
    "capture": ("capture", "record a live camera and a tracker together (video, frame times, tracker log)"),
    "collect": ("collect", "collect paired FOB/truth samples into a crash-safe journal"),
    "demo": ("demo", "the whole story on the simulated lab, ending in a report"),
    "emulate": ("emulate", "emulate devices on pseudo-terminals"),
    "experiment": ("experiment", "reproduce the paper's experiments on the simulated labs"),
    "fob": ("fob", "talk to a Flock of Birds: info, stream, record"),
    "import": ("importers", "convert UNC MagTrack or NDI Track recordings to the interchange CSV"),
    "loop": ("loop", "calibrate the transformation loop (receiver2tip, base2transmitter)"),
    "lut": ("lut", "build, apply and evaluate correction tables"),
    "orientation": ("orientation", "measure and correct orientation-dependent tracker error"),
    "report": ("report", "write a run's HTML report and metrics.json"),
    "restricted": ("restricted", "orientation-restricted (hmd) vs general collections: the paper's §6 trade-off"),
    "run": ("run", "run the see-through pipeline and measure misregistration"),
    "serve": ("serve", "correct a tracker live: OpenIGTLink (3D Slicer) and a Flock of Birds proxy pty"),
    "sim": ("sim", "the simulated lab: survey its errors, collect sample sessions"),
    "tracker": ("tracker", "read any tracker (FOB port, sim://, igtl://): stream, record"),
}


def _command_in(argv: list[str]) -> str | None:
    """The sub-command ``argv`` names: its first argument, unless that is an option."""
    return argv[0] if argv and argv[0] in COMMANDS else None


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    """The ``arreg`` parser. Every command is listed; only the one ``argv`` names (all of them
    when ``argv`` is None) is configured, which imports its module."""
    parser = argparse.ArgumentParser(
        prog="arreg",
        description="AR registration toolkit: calibrate a magnetic tracker against a truth tracker, "
                    "correct its readings, and measure overlay misregistration.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    wanted = COMMANDS if argv is None else {_command_in(argv)}
    for name, (module, help_text) in COMMANDS.items():
        command = sub.add_parser(name, help=help_text)
        if name in wanted:
            importlib.import_module(f"arreg.app.commands.{module}").configure(command)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else [str(a) for a in argv]
    args = build_parser(argv).parse_args(argv)
    args.command_line = shlex.join(["arreg", *argv])  # for results that record what made them
    try:
        return int(args.func(args) or 0)
    except InputError as exc:
        print(f"arreg: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("arreg: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # stdout closed early (`arreg ... | head`): not an error of ours; silence the flush at exit
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as exc:
        # the safety net: a filesystem or device error the command did not foresee is one line,
        # naming the path, never a traceback (outputs are checked before work: commands/outputs.py)
        print(f"arreg: error: {_os_error_line(exc)}", file=sys.stderr)
        return 2 if exc.filename else 1


def _os_error_line(exc: OSError) -> str:
    reason = exc.strerror or str(exc) or type(exc).__name__
    names = [os.fspath(n) for n in (exc.filename, exc.filename2) if n is not None]
    return ": ".join([" -> ".join(map(str, names)), reason] if names else [reason])


if __name__ == "__main__":
    sys.exit(main())
