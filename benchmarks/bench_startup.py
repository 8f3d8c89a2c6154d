"""Start-up: whole ``arreg`` processes that only parse (help, an argument error) vs ``python -c pass``.

The cost a user waits for before any work is the interpreter, the imports and the parser:
each case is a fresh process of the venv's ``arreg`` script, timed from spawn to exit. The
named baseline is the same interpreter doing nothing (``python -c pass``), measured in the same
run; the cases are timed in turns (one round runs every case once), so a change of load falls on
all of them alike. Target: every case at most 0.3 s wall.

Cases: ``arreg --help``, ``arreg CMD --help`` for every command of
:data:`arreg.app.cli.COMMANDS`, and one argument error (exit status 2).
"""
from __future__ import annotations

import statistics
import subprocess
import sys
import time
from pathlib import Path

from arreg.app.cli import COMMANDS

ROUNDS = 10
TARGET_S = 0.3
BASELINE = "python -c pass"
ARGUMENT_ERROR = ["sim", "survey", "--poses", "0"]  # rejected by the parser: exit 2


def arreg_script() -> Path:
    """The ``arreg`` console script of the interpreter running this (the venv's)."""
    return Path(sys.executable).parent / "arreg"


def cases() -> dict[str, tuple[list[str], int]]:
    """``{label: (argv, expected exit status)}``, the baseline first."""
    arreg = str(arreg_script())
    out = {BASELINE: ([sys.executable, "-c", "pass"], 0), "arreg --help": ([arreg, "--help"], 0)}
    out.update({f"arreg {name} --help": ([arreg, name, "--help"], 0) for name in COMMANDS})
    out["arreg " + " ".join(ARGUMENT_ERROR) + " (exit 2)"] = ([arreg, *ARGUMENT_ERROR], 2)
    return out


def _wall_seconds(argv: list[str], expected: int) -> float:
    t0 = time.perf_counter()
    rc = subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL).returncode
    elapsed = time.perf_counter() - t0
    if rc != expected:
        raise RuntimeError(f"{' '.join(argv)} exited {rc}, expected {expected}")
    return elapsed


def measure(rounds: int = ROUNDS) -> dict[str, float]:
    """Median wall seconds per case over ``rounds`` rounds (after one untimed warm-up round)."""
    todo = cases()
    for argv, expected in todo.values():  # warm the page cache and the .pyc files
        _wall_seconds(argv, expected)
    times: dict[str, list[float]] = {label: [] for label in todo}
    for _ in range(rounds):
        for label, (argv, expected) in todo.items():
            times[label].append(_wall_seconds(argv, expected))
    return {label: statistics.median(t) for label, t in times.items()}


def main() -> dict:
    medians = measure()
    base = medians[BASELINE]
    print(f"{'case':44s} {'median s':>9s} {'x ' + BASELINE:>16s}  <= {TARGET_S} s")
    for label, seconds in medians.items():
        verdict = "" if label == BASELINE else ("met" if seconds <= TARGET_S else "NOT met")
        print(f"{label:44s} {seconds:9.3f} {seconds / base:16.1f}  {verdict}")
    worst = max((s, label) for label, s in medians.items() if label != BASELINE)
    print(f"slowest: {worst[1]} {worst[0]:.3f} s (medians of {ROUNDS} rounds)")
    return {"rounds": ROUNDS, "target_s": TARGET_S, "baseline": BASELINE, "median_s": medians,
            "ratio_to_baseline": {label: s / base for label, s in medians.items()},
            "all_met": worst[0] <= TARGET_S, "slowest": worst[1]}


if __name__ == "__main__":
    main()
