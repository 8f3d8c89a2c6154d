"""Flock of Birds stream decoding: the vectorised parser vs a byte-by-byte decoder.

Both turn the same 20000 group-mode POSITION/QUATERNION records (15 bytes each, two
birds, fed in 4 KiB chunks, a typical serial read) into signed words; the baseline is
:func:`arreg.tracking.fob.parser.naive_parse`, a per-byte state machine with the same framing
rules. The parser is also timed through to metres and quaternions. Also: latency from the
last byte of a record to its pose (parser feed of one record + decode to metres/quaternion),
and in-process emulator throughput (driver POINT and STREAM through the protocol bytes on the
UNC lab, each read a :class:`~arreg.tracking.readings.TrackerReadings` batch).
"""
from __future__ import annotations

import statistics
import time

import numpy as np

from benchmarks.timing import median_seconds
from arreg.tracking.fob.driver import FobConfig, FobDriver
from arreg.tracking.fob.parser import StreamParser, naive_parse
from arreg.tracking.fob.records import Format, Layout, decode_pose, encode_record

N_RECORDS = 20000
CHUNK = 4096
REPEATS = 5
LAYOUT = Layout(Format.POSITION_QUATERNION, group=True)


def _stream(rng) -> bytes:
    words = rng.integers(-8192, 8192, size=(N_RECORDS, 7)) * 4
    return b"".join(encode_record(w, LAYOUT, address=2 + i % 2) for i, w in enumerate(words))


def _parse_vectorised(data: bytes, to_pose: bool = False) -> int:
    parser = StreamParser(LAYOUT)
    n = 0
    for i in range(0, len(data), CHUNK):
        batch = parser.feed(data[i:i + CHUNK])
        if to_pose:
            decode_pose(batch.words, LAYOUT.format, 144.0)
        n += len(batch)
    return n


def _parse_naive(data: bytes) -> int:
    return len(naive_parse(data, LAYOUT))


def _latency_us(data: bytes, repeats: int = 2000) -> float:
    parser = StreamParser(LAYOUT)
    record = data[:LAYOUT.n_bytes]
    times = []
    for _ in range(repeats):
        parser.feed(record[:-1])
        t0 = time.perf_counter()
        batch = parser.feed(record[-1:])
        decode_pose(batch.words, LAYOUT.format, 144.0)
        times.append(time.perf_counter() - t0)
    return statistics.median(times) * 1e6


def _emulator_rates() -> dict:
    fob = FobDriver("sim://unc-lab?birds=1&ert=1", FobConfig(ert=True))
    fob.initialize()
    n = 300
    t_point = median_seconds(lambda: [fob.point() for _ in range(n)], repeats=3)
    t_sim0 = fob.port.monotonic()
    t_stream = median_seconds(lambda: list(fob.readings(n)), repeats=3)
    sim_s = (fob.port.monotonic() - t_sim0) / 4  # 1 warm-up + 3 repeats
    fob.close()
    return {"point_per_s": n / t_point, "stream_per_s": n / t_stream,
            "stream_faster_than_real_time": sim_s / t_stream}


def main() -> dict:
    data = _stream(np.random.default_rng(0))
    assert _parse_vectorised(data) == _parse_naive(data) == N_RECORDS
    t_vec = median_seconds(lambda: _parse_vectorised(data), repeats=REPEATS)
    t_pose = median_seconds(lambda: _parse_vectorised(data, to_pose=True), repeats=REPEATS)
    t_naive = median_seconds(lambda: _parse_naive(data), repeats=REPEATS)
    results = {
        "parser_records_per_s": N_RECORDS / t_vec,
        "naive_records_per_s": N_RECORDS / t_naive,
        "speedup_vs_naive": t_naive / t_vec,
        "parser_to_pose_records_per_s": N_RECORDS / t_pose,
        "last_byte_to_pose_us": _latency_us(data),
        **_emulator_rates(),
    }
    print(f"{'stream parser to words (4 KiB chunks)':<44} {results['parser_records_per_s']:>12,.0f} records/s")
    print(f"{'naive byte-by-byte decoder to words (baseline)':<44} {results['naive_records_per_s']:>12,.0f} records/s")
    print(f"{'speed-up':<44} {results['speedup_vs_naive']:>12.1f} x")
    print(f"{'stream parser to metres + quaternions':<44} {results['parser_to_pose_records_per_s']:>12,.0f} records/s")
    print(f"{'last byte -> pose (median, one record)':<44} {results['last_byte_to_pose_us']:>12.1f} us")
    print(f"{'in-process POINT on unc-lab':<44} {results['point_per_s']:>12,.0f} readings/s")
    print(f"{'in-process STREAM on unc-lab':<44} {results['stream_per_s']:>12,.0f} readings/s "
          f"({results['stream_faster_than_real_time']:.1f}x real time)")
    return results


if __name__ == "__main__":
    main()
