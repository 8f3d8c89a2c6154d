"""OpenIGTLink input: parsing rate of TRANSFORM messages, and receive -> reading latency.

Parsing (one core, no socket): 20000 TRANSFORM messages packed by pyigtl, fed to
:class:`~arreg.tracking.igtl.wire.MessageReader` and turned into readings by
:func:`~arreg.tracking.igtl.client.pose_rows` (header checks, CRC-64, rigidity check, mm -> m,
quaternion), once one message per feed (a live stream at 100 Hz: one recv per message) and
once in 64 KiB feeds (a backlog). The baseline is pyigtl's own unpacking of the same bytes,
message by message as its receiver does (``parse_header``, ``create_message``, ``unpack``:
no CRC check, no rigidity check, a 4x4 matrix in millimetres).

Latency: a loopback sender in another process (as PlusServer is) writes one TRANSFORM every
10 ms (100 Hz) to an
:class:`~arreg.tracking.igtl.client.IgtlTracker`; for each reading, the time from its
``t_read_s`` (taken when the recv that read its bytes returned) to the moment
:meth:`~arreg.tracking.igtl.client.IgtlTracker.readings` handed it to the caller (which
includes the caller thread's wake-up). p50/p99 over 2000 messages per repeat, medians over
repeats.
"""
from __future__ import annotations

import multiprocessing
import statistics
import time

import numpy as np
import pyigtl

from benchmarks.timing import median_seconds
from arreg.calib import rotations as rot
from arreg.tracking.igtl.client import OWN_DROPS, IgtlTracker, pose_rows
from arreg.tracking.igtl.wire import HEADER_SIZE, MessageReader
from tests.igtl_servers import LoopbackSender, transform_bytes

N_MESSAGES = 20000
CHUNK = 1 << 16
REPEATS = 5
LATENCY_MESSAGES = 2000
LATENCY_RATE_HZ = 100.0
LATENCY_REPEATS = 3


def _messages(rng) -> list[bytes]:
    q = rot.normalize(rng.normal(size=(N_MESSAGES, 4)))
    m = np.tile(np.eye(4), (N_MESSAGES, 1, 1))
    m[:, :3, :3] = rot.matrix_from_quat(q)
    m[:, :3, 3] = rng.uniform(-500, 500, size=(N_MESSAGES, 3))
    return [transform_bytes("ProbeToTracker", mi, 1.7e9 + 0.01 * i) for i, mi in enumerate(m)]


def _ours(chunks: list[bytes]) -> int:
    reader, devices, dropped = MessageReader(), {}, dict.fromkeys(OWN_DROPS, 0)
    n = 0
    for chunk in chunks:
        n += len(pose_rows(reader.feed(chunk), 0.0, "ProbeToTracker", 1e-3, devices, dropped))
    return n


def _framing_only(chunks: list[bytes]) -> int:
    reader = MessageReader()
    return sum(len(reader.feed(chunk)) for chunk in chunks)


def _pyigtl(messages: list[bytes]) -> int:
    n = 0
    for data in messages:
        fields = pyigtl.MessageBase.parse_header(data[:HEADER_SIZE])
        message = pyigtl.MessageBase.create_message(fields["message_type"])
        message.unpack(fields, data[HEADER_SIZE:HEADER_SIZE + fields["body_size"]])
        n += 1
    return n


def _sender_process(conn, n: int, rate_hz: float) -> None:
    """A loopback sender in its own process (as PlusServer would be): ``n`` TRANSFORMs at ``rate_hz``."""
    with LoopbackSender() as sender:
        conn.send(sender.port)
        sender.wait_for_client(timeout_s=10.0)
        matrix = np.eye(4)
        t0 = time.perf_counter()
        for i in range(n):
            delay = t0 + i / rate_hz - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
            matrix[0, 3] = i
            sender.send_transform("ProbeToTracker", matrix, time.time())
        conn.recv()  # the reader has everything: close


def _latency_once() -> np.ndarray:
    """Seconds from each reading's receipt to its hand-over by readings(), 100 Hz loopback."""
    parent, child = multiprocessing.Pipe()
    sender = multiprocessing.get_context("spawn").Process(
        target=_sender_process, args=(child, LATENCY_MESSAGES, LATENCY_RATE_HZ), daemon=True)
    sender.start()
    try:
        if not parent.poll(30.0):
            raise RuntimeError("the sender process did not start")
        tracker = IgtlTracker(f"igtl://127.0.0.1:{parent.recv()}/ProbeToTracker")
        try:
            latency = []
            for batch in tracker.readings(LATENCY_MESSAGES):
                now = tracker.clock()
                latency.extend((now - batch.read_times_s()).tolist())
                if len(latency) % 500 < len(batch):
                    print(f"  latency: {len(latency)}/{LATENCY_MESSAGES} readings", flush=True)
        finally:
            tracker.close()
        parent.send("done")
    finally:
        sender.join(timeout=10.0)
        if sender.is_alive():
            sender.terminate()
    return np.array(latency)


def main() -> dict:
    messages = _messages(np.random.default_rng(0))
    stream = b"".join(messages)
    backlog = [stream[i:i + CHUNK] for i in range(0, len(stream), CHUNK)]
    assert _ours(messages) == _ours(backlog) == _pyigtl(messages) == N_MESSAGES
    t_live = median_seconds(lambda: _ours(messages), repeats=REPEATS)
    t_backlog = median_seconds(lambda: _ours(backlog), repeats=REPEATS)
    t_framing = median_seconds(lambda: _framing_only(messages), repeats=REPEATS)
    t_pyigtl = median_seconds(lambda: _pyigtl(messages), repeats=REPEATS)
    runs = [_latency_once() for _ in range(LATENCY_REPEATS)]
    results = {
        "readings_per_s_one_message_per_feed": N_MESSAGES / t_live,
        "readings_per_s_64k_feeds": N_MESSAGES / t_backlog,
        "framing_only_messages_per_s": N_MESSAGES / t_framing,
        "pyigtl_unpack_messages_per_s": N_MESSAGES / t_pyigtl,
        "ratio_one_message_per_feed_vs_pyigtl": t_pyigtl / t_live,
        "ratio_64k_feeds_vs_pyigtl": t_pyigtl / t_backlog,
        "latency_messages_per_repeat": min(len(r) for r in runs),
        "latency_p50_ms": statistics.median(float(np.percentile(r, 50)) * 1e3 for r in runs),
        "latency_p99_ms": statistics.median(float(np.percentile(r, 99)) * 1e3 for r in runs),
        "latency_max_ms": statistics.median(float(r.max()) * 1e3 for r in runs),
    }
    r = results
    print(f"{'TRANSFORM -> readings, one message per feed':<48} {r['readings_per_s_one_message_per_feed']:>10,.0f} /s")
    print(f"{'TRANSFORM -> readings, 64 KiB feeds':<48} {r['readings_per_s_64k_feeds']:>10,.0f} /s")
    print(f"{'framing + CRC only, one message per feed':<48} {r['framing_only_messages_per_s']:>10,.0f} /s")
    print(f"{'pyigtl parse_header + unpack (baseline)':<48} {r['pyigtl_unpack_messages_per_s']:>10,.0f} /s")
    print(f"{'ratio (one per feed / 64 KiB) vs pyigtl':<48} {r['ratio_one_message_per_feed_vs_pyigtl']:>9.2f}x "
          f"/ {r['ratio_64k_feeds_vs_pyigtl']:.2f}x")
    print(f"{'receive -> readings(), 100 Hz loopback':<48} p50 {r['latency_p50_ms']:.3f} ms  "
          f"p99 {r['latency_p99_ms']:.3f} ms  max {r['latency_max_ms']:.3f} ms "
          f"({r['latency_messages_per_repeat']} readings x {LATENCY_REPEATS})")
    return results


if __name__ == "__main__":
    main()
