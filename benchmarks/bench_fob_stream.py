"""The FOB driver's own part of a reading's latency on a pty, idle-line wait vs in-sync acceptance.

``arreg emulate fob`` runs in its own process on a pseudo-terminal (the real Flock's serial
path through pyserial); arreg's driver streams from it, and each reading's latency is its
``t_read_s`` (the read returned) to the moment the driver yielded it: the parser, the
end-of-record confirmation and the decode. Both modes run in turn,
``ROUNDS`` times each (a fresh device process each time), medians of their per-round p50/p99; the baseline is the idle-line wait
(``FobConfig.accept_in_sync=False``, what collection uses), the other what ``arreg serve`` uses.
Then one record's parser feed + flush + decode, warm and 10 ms apart (as at 100 Hz), in-process.

    python -m benchmarks.bench_fob_stream            # make bench: 3 rounds of 4 s per mode
"""
from __future__ import annotations

import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROUNDS = 3
SECONDS = 4.0
WARMUP_READINGS = 50


def _device(link: Path) -> subprocess.Popen:
    proc = subprocess.Popen([sys.executable, "-m", "arreg.app.cli", "emulate", "fob", "--link", str(link), "--lab",
                             "unc-lab", "--birds", "1", "--no-ert"],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    proc.stdout.readline()  # "LINK -> /dev/pts/N": the pty is there
    return proc


def _stream_ms(link: Path, accept_in_sync: bool, seconds: float) -> np.ndarray:
    from arreg.tracking.tracker_port import open_tracker

    lat = []
    with open_tracker(str(link), accept_in_sync=accept_in_sync) as tracker:
        t0 = time.monotonic()
        for batch in tracker.readings():
            now = time.monotonic()
            lat += [now - t for t in batch.read_times_s().tolist()]
            if now - t0 > seconds:
                break
    return 1e3 * np.array(lat[WARMUP_READINGS:])


def _one_record_us(gap_s: float, n: int = 300) -> float:
    from arreg.calib import rotations as rot
    from arreg.tracking.fob.driver import FobConfig, FobDriver
    from arreg.tracking.fob.records import Format, encode_pose, encode_words

    class _Idle:  # the driver's port, never read here
        timeout = 0.1

    rng = np.random.default_rng(0)
    records = [encode_words(encode_pose(rng.uniform(-0.5, 0.5, 3), rot.normalize(rng.normal(size=4)),
                                        Format.POSITION_QUATERNION, 36.0)) for _ in range(n)]
    fob = FobDriver(_Idle(), FobConfig(format=Format.POSITION_QUATERNION))
    times = []
    for record in records:
        if gap_s:
            time.sleep(gap_s)
        t0 = time.perf_counter()
        fob.parser.feed(record)
        fob._to_readings(fob.parser.flush(), 0.0, True)
        times.append(time.perf_counter() - t0)
    return 1e6 * statistics.median(times)


def main(argv: list[str] | None = None) -> dict:
    results: dict = {"rounds": ROUNDS, "seconds": SECONDS, "modes": {}}
    per_mode: dict[str, list] = {"wait-idle (baseline)": [], "in-sync": []}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(ROUNDS):
            for mode, accept in (("wait-idle (baseline)", False), ("in-sync", True)):
                link = Path(tmp) / f"fob-{r}-{int(accept)}"
                device = _device(link)  # a fresh device each time, as a host opening a Flock after power-up
                try:
                    ms = _stream_ms(link, accept, SECONDS)
                finally:
                    device.terminate()
                    device.wait(10)
                per_mode[mode].append((np.percentile(ms, 50), np.percentile(ms, 99)))
    for mode, rows in per_mode.items():
        p50, p99 = statistics.median(r[0] for r in rows), statistics.median(r[1] for r in rows)
        results["modes"][mode] = {"p50_ms": round(p50, 3), "p99_ms": round(p99, 3)}
        print(f"driver part, {mode}: p50 {p50:.3f} ms, p99 {p99:.3f} ms (median of {ROUNDS} rounds)")
    base, fast = results["modes"]["wait-idle (baseline)"], results["modes"]["in-sync"]
    results["p50_ratio_baseline_over_in_sync"] = round(base["p50_ms"] / fast["p50_ms"], 2)
    print(f"in-sync acceptance: p50 {results['p50_ratio_baseline_over_in_sync']:.2f}x lower than the idle-line wait")
    results["one_record_us"] = {"warm": round(_one_record_us(0.0), 1), "10_ms_apart": round(_one_record_us(0.01), 1)}
    print(f"one record, feed + flush + decode: {results['one_record_us']['warm']} us warm, "
          f"{results['one_record_us']['10_ms_apart']} us 10 ms apart")
    return results


if __name__ == "__main__":
    import json

    print(json.dumps(main(sys.argv[1:]), indent=2))
