"""Run every ``benchmarks/bench_*.py`` (or those named) and write their results as JSON.

Each benchmark module has ``main() -> dict`` that prints its own table and returns its
figures: ratios against a baseline measured in the same run, medians over repeats.

    python -m benchmarks.run               # all
    python -m benchmarks.run sim lut       # bench_sim.py and bench_lut.py
    python -m benchmarks.run startup       # bench_startup.py: arreg --help and friends, whole processes
"""
from __future__ import annotations

import argparse
import importlib
import json
import platform
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", help="benchmark names (bench_NAME.py); default all")
    parser.add_argument("-o", "--out", default=str(HERE / "out" / "results.json"), help="JSON results file")
    args = parser.parse_args(argv)
    names = args.names or sorted(p.stem[len("bench_"):] for p in HERE.glob("bench_*.py"))
    results = {"machine": {"python": platform.python_version(), "processor": platform.processor(),
                           "cpus": __import__("os").cpu_count()}, "benchmarks": {}}
    for name in names:
        module = importlib.import_module(f"benchmarks.bench_{name}")
        print(f"\n== {name} ==", flush=True)
        t0 = time.perf_counter()
        results["benchmarks"][name] = module.main()
        print(f"({time.perf_counter() - t0:.1f} s)")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=2, default=float))
    print(f"\nresults: {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
