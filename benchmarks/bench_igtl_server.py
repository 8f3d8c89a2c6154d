"""OpenIGTLink output: send -> bytes at a client in another process, and what ``send()`` costs.

:class:`~arreg.tracking.igtl.server.IgtlServer` in this process; two clients, each a process of
its own (as 3D Slicer is), reading a raw socket and framing with
:class:`~arreg.tracking.igtl.wire.MessageReader`. At 100 Hz the sender does what ``arreg serve``
does for one reading: it takes ``t = time.monotonic()``, packs two TRANSFORMs
(:func:`~arreg.tracking.igtl.server.transform_message`, the corrected pose and the raw one)
whose header timestamp is ``t`` (a benchmark abuse of the field: the clients share the
machine's monotonic clock), and sends both. Each client takes ``time.monotonic()`` when the
recv that completed a message returned; latency = that minus the stamp, so it includes the
packing, ``send()``, the server thread's wake-up and write, loopback TCP and the client's
wake-up. p50/p99 over 2000 messages per client per repeat (1000 readings x 2), medians over
repeats.

``ours`` writes each client in ``send()`` (non-blocking) and leaves only what the kernel would
not take to its selector thread; for a healthy client, ``send()`` returning is the message
written, so ``send_p50_us``/``send_p99_us`` are also send -> written. Baselines, the same
harness: ``direct``, each client socket written with a blocking ``sendall`` in the caller's
thread (the floor, but one stalled client blocks the caller and everyone); and
``thread_per_client``, an accept thread plus one writer thread per client blocked on its own
``queue.Queue`` (the other design the issue considered).
"""
from __future__ import annotations

import multiprocessing
import queue
import socket
import statistics
import threading
import time

import numpy as np

from arreg.tracking.igtl.server import IgtlServer, transform_message
from arreg.tracking.igtl.wire import MessageReader

READINGS = 1000  # per repeat; two messages each
RATE_HZ = 100.0
CLIENTS = 2
REPEATS = 3
DEVICES = ("ReceiverToTracker", "ReceiverToTrackerRaw")


def _client_process(port: int, n: int, conn) -> None:
    """Read ``n`` messages from ``127.0.0.1:port``; send back each one's receive - stamp (s)."""
    sock = socket.create_connection(("127.0.0.1", port), timeout=30.0)
    reader, latency = MessageReader(), []
    conn.send("connected")
    while len(latency) < n:
        data = sock.recv(1 << 16)
        now = time.monotonic()
        if not data:
            break
        latency += [now - m.t_sender_s for m in reader.feed(data)]
    sock.close()
    conn.send(np.array(latency))


class _DirectServer:
    """Baseline: ``sendall`` to each client from the caller's thread."""

    def __init__(self):
        self._listener = socket.create_server(("127.0.0.1", 0))
        self.port = self._listener.getsockname()[1]
        self.clients: list[socket.socket] = []
        threading.Thread(target=self._accept, daemon=True).start()

    def _accept(self) -> None:
        while True:
            try:
                sock, _ = self._listener.accept()
            except OSError:
                return
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            self._add(sock)

    def _add(self, sock: socket.socket) -> None:
        self.clients.append(sock)

    def wait_for_clients(self, count: int, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while len(self.clients) < count and time.monotonic() < deadline:
            time.sleep(0.005)
        return len(self.clients) >= count

    def send(self, data: bytes) -> None:
        for sock in self.clients:
            sock.sendall(data)

    def close(self) -> None:
        self._listener.close()
        for sock in self.clients:
            sock.close()


class _ThreadPerClientServer(_DirectServer):
    """Baseline: a writer thread per client, blocked on its own bounded queue."""

    def __init__(self):
        self.queues: list[queue.Queue] = []
        super().__init__()

    def _add(self, sock: socket.socket) -> None:
        q: queue.Queue = queue.Queue(256)
        threading.Thread(target=self._write, args=(sock, q), daemon=True).start()
        self.queues.append(q)
        self.clients.append(sock)

    @staticmethod
    def _write(sock: socket.socket, q: queue.Queue) -> None:
        while (data := q.get()) is not None:
            try:
                sock.sendall(data)
            except OSError:
                return

    def send(self, data: bytes) -> None:
        for q in self.queues:
            try:
                q.put_nowait(data)
            except queue.Full:
                pass

    def close(self) -> None:
        for q in self.queues:
            q.put(None)
        super().close()


def _run_once(make_server) -> dict:
    server = make_server()
    ctx = multiprocessing.get_context("spawn")
    pipes, procs = [], []
    n_messages = READINGS * len(DEVICES)
    try:
        for _ in range(CLIENTS):
            parent, child = ctx.Pipe()
            proc = ctx.Process(target=_client_process, args=(server.port, n_messages, child), daemon=True)
            proc.start()
            pipes.append(parent)
            procs.append(proc)
        for parent in pipes:
            if not parent.poll(60.0):
                raise RuntimeError("a client process did not start")
            parent.recv()
        if not server.wait_for_clients(CLIENTS, timeout_s=10.0):
            raise RuntimeError("the clients did not connect")
        matrix = np.eye(4)
        send_s = []
        t0 = time.perf_counter()
        for i in range(READINGS):
            delay = t0 + i / RATE_HZ - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
            matrix[0, 3] = i
            t = time.monotonic()
            for device in DEVICES:
                data = transform_message(device, matrix, t)
                ts = time.perf_counter()
                server.send(data)
                send_s.append(time.perf_counter() - ts)
            if (i + 1) % 250 == 0:
                print(f"    {i + 1}/{READINGS} readings", flush=True)
        latency = np.concatenate([parent.recv() if parent.poll(30.0) else np.array([np.nan]) for parent in pipes])
    finally:
        server.close()
        for proc in procs:
            proc.join(timeout=10.0)
            if proc.is_alive():
                proc.terminate()
    if len(latency) != CLIENTS * n_messages or np.isnan(latency).any():
        raise RuntimeError(f"the clients got {len(latency)} of {CLIENTS * n_messages} messages")
    send = np.array(send_s)
    return {"p50_ms": float(np.percentile(latency, 50)) * 1e3, "p99_ms": float(np.percentile(latency, 99)) * 1e3,
            "max_ms": float(latency.max()) * 1e3, "send_p50_us": float(np.percentile(send, 50)) * 1e6,
            "send_p99_us": float(np.percentile(send, 99)) * 1e6}


def _median(runs: list[dict]) -> dict:
    return {key: statistics.median(r[key] for r in runs) for key in runs[0]}


def main() -> dict:
    designs = {"ours": lambda: IgtlServer("127.0.0.1", 0), "thread_per_client": _ThreadPerClientServer,
               "direct": _DirectServer}
    results = {"messages_per_client_per_repeat": READINGS * len(DEVICES), "clients": CLIENTS,
               "rate_hz": RATE_HZ, "repeats": REPEATS}
    for name, make in designs.items():
        print(f"  {name}:", flush=True)
        r = _median([_run_once(make) for _ in range(REPEATS)])
        results.update({f"{name}_{key}": value for key, value in r.items()})
        print(f"{name:<20} send -> client  p50 {r['p50_ms']:.3f} ms  p99 {r['p99_ms']:.3f} ms  "
              f"max {r['max_ms']:.3f} ms   send() p50 {r['send_p50_us']:.1f} us  p99 {r['send_p99_us']:.1f} us",
              flush=True)
    m = np.eye(4)
    n = 20000
    t0 = time.perf_counter()
    for i in range(n):
        transform_message("ReceiverToTracker", m, 1.7e9 + i)
    results["transform_message_us"] = (time.perf_counter() - t0) / n * 1e6
    print(f"{'transform_message':<20} {results['transform_message_us']:.1f} us a message")
    return results


if __name__ == "__main__":
    main()
