"""``arreg``: the command line. Sub-commands live one per module in ``app/commands``."""
from __future__ import annotations

import argparse
import os
import importlib
import pkgutil
import sys

from arreg.calib.errors import InputError

import arreg.app.commands


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="arreg",
        description="AR registration toolkit: calibrate a magnetic tracker against a truth tracker, "
                    "correct its readings, and measure overlay misregistration.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for info in sorted(pkgutil.iter_modules(arreg.app.commands.__path__), key=lambda m: m.name):
        module = importlib.import_module(f"arreg.app.commands.{info.name}")
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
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


if __name__ == "__main__":
    sys.exit(main())
