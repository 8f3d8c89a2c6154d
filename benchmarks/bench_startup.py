"""Start-up: whole ``arreg`` processes that only parse (help, an argument error) vs ``python -c pass``.

The cost a user waits for before any work is the interpreter, the imports and the parser:
each case is a fresh process of the venv's ``arreg`` script, timed from spawn to exit. The
named baseline is the same interpreter doing nothing (``python -c pass``), measured in the same
run; the cases are timed in turns (one round runs every case once), so a change of load falls on
all of them alike. Target: every case at most 0.3 s wall.

Cases: ``arreg --help``, ``arreg CMD --help`` for every command of
:data:`arreg.app.cli.COMMANDS`, and one argument error (exit status 2). Each is also run on the
baseline revision (:mod:`benchmarks.baseline`, as ``python -m app.cli``), in the same rounds.
"""
from __future__ import annotations

import statistics
import subprocess
import sys
import time
from pathlib import Path

from arreg.app.cli import COMMANDS
from benchmarks.baseline import BASELINE_REV, baseline_env, baseline_tree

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


def _before(argv: list[str]) -> list[str]:
    """The same case on the baseline revision: its CLI module run by this interpreter."""
    return [sys.executable, "-m", "app.cli", *argv[1:]] if argv[0] == str(arreg_script()) else argv


def _wall_seconds(argv: list[str], expected: int, env: dict | None = None, cwd: Path | None = None) -> float:
    t0 = time.perf_counter()
    rc = subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env, cwd=cwd).returncode
    elapsed = time.perf_counter() - t0
    if rc != expected:
        raise RuntimeError(f"{' '.join(argv)} exited {rc}, expected {expected}")
    return elapsed


def measure(rounds: int = ROUNDS) -> tuple[dict[str, float], dict[str, float]]:
    """Median wall seconds per case over ``rounds`` rounds (after one untimed warm-up round),
    now and on the baseline revision, each round running every case of both."""
    todo = cases()
    tree = baseline_tree()  # run from inside it: this checkout's own app/ must not be found first
    env = baseline_env(tree)
    runs = [(label, "now", argv, expected, None, None) for label, (argv, expected) in todo.items()]
    runs += [(label, "before", _before(argv), expected, env, tree) for label, (argv, expected) in todo.items()
             if label != BASELINE]
    for _, _, argv, expected, e, cwd in runs:  # warm the page cache and the .pyc files
        _wall_seconds(argv, expected, e, cwd)
    times: dict[tuple[str, str], list[float]] = {(label, when): [] for label, when, *_ in runs}
    for _ in range(rounds):
        for label, when, argv, expected, e, cwd in runs:
            times[label, when].append(_wall_seconds(argv, expected, e, cwd))
    medians = {key: statistics.median(t) for key, t in times.items()}
    return ({label: s for (label, when), s in medians.items() if when == "now"},
            {label: s for (label, when), s in medians.items() if when == "before"})


def main() -> dict:
    medians, before = measure()
    base = medians[BASELINE]
    print(f"{'case':44s} {'median s':>9s} {'x ' + BASELINE:>16s} {BASELINE_REV + ' s':>11s}  <= {TARGET_S} s")
    for label, seconds in medians.items():
        verdict = "" if label == BASELINE else ("met" if seconds <= TARGET_S else "NOT met")
        then = f"{before[label]:11.3f}" if label in before else " " * 11
        print(f"{label:44s} {seconds:9.3f} {seconds / base:16.1f} {then}  {verdict}")
    worst = max((s, label) for label, s in medians.items() if label != BASELINE)
    print(f"slowest: {worst[1]} {worst[0]:.3f} s (medians of {ROUNDS} rounds)")
    return {"rounds": ROUNDS, "target_s": TARGET_S, "baseline": BASELINE, "median_s": medians,
            "ratio_to_baseline": {label: s / base for label, s in medians.items()},
            "before_rev": BASELINE_REV, "before_median_s": before,
            "all_met": worst[0] <= TARGET_S, "slowest": worst[1]}


if __name__ == "__main__":
    main()
