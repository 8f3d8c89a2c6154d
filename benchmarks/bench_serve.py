"""``arreg serve`` sustained: a ``sim://`` Flock at the device's rate, two OpenIGTLink clients, a FOB host.

The service (:class:`arreg.app.serve.service.Service`, as ``arreg serve`` runs it) reads
``sim://unc-lab`` (one bird, then two: 103.3 Hz each, paced to real time), corrects every
reading with a LUT built from a simulated collection around the trajectory, and serves it to

* two OpenIGTLink clients in another process (pyigtl's ``OpenIGTLinkClient``, as 3D Slicer
  would connect), counting the ``NAME`` and ``NAMERaw`` messages they receive;
* a FOB host in a third process (arreg's own :class:`~arreg.tracking.fob.driver.FobDriver`, as
  ``vrpn_Tracker_Flock`` would be) streaming from the proxy pty.

Figures: sustained rate (readings served / s, and the lowest one-second rate after the first
2 s), the added latency after the first 2 s (the start-up's backlog left out) (the reading's bytes read -> its OpenIGTLink messages written, and -> its FOB record written on the pty;
p50/p99 over the whole run, from 10 us bins; the part after the driver handed the batch over
beside it), drops (client queues, the source's own, the pty's), what the clients and the FOB
host received. Targets (issue 14): >= 100 Hz per bird, p50 <= 0.5 ms, p99 <= 2 ms.

    python -m benchmarks.bench_serve --minutes 10 --birds 1   # the long run in RESULTS.md
    python -m benchmarks.run serve                            # make bench: 0.5 min each, 1 and 2 birds
"""
from __future__ import annotations

import argparse
import multiprocessing
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

DEFAULT_MINUTES = 0.5
WARMUP_S = 2.0
TARGETS = {"rate_hz_per_bird": 100.0, "p50_ms": 0.5, "p99_ms": 2.0}
SOURCES = ("sim", "pty", "pty-wait-idle", "igtl")


def _model(directory: Path) -> Path:
    """A LUT around the head trajectory of sim://unc-lab (both birds), for unc-lab's receiver."""
    from arreg.app.cli import main
    from arreg.app.studies import orientation_dependence as st
    from arreg.calib.readings_csv import write_readings
    from arreg.tracking.resources import lab_path
    from arreg.tracking.sim.lab import Lab

    lab = Lab.from_toml(lab_path("unc-lab"))
    rng = np.random.default_rng([7, 0])
    lo, hi = np.array([0.25, -0.2, 0.3]), np.array([0.6, 0.35, 0.65])
    position = lo + rng.random((1200, 3)) * (hi - lo)
    quat = st.human_orientations(rng.random((1200, 3)), lab.config["operator"])
    write_readings(directory / "train.csv", st.still_readings(lab, position, quat, 7),
                   [f"receiver_serial: {lab.receiver_serial}", "lab: unc-lab"])
    model = directory / "lut.npz"
    assert main(["lut", "build", str(directory / "train.csv"), "-o", str(model)]) == 0
    return model


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _clients_process(port: int, names: list[str], stop, conn) -> None:
    """Two pyigtl clients of 127.0.0.1:port; sends back the messages each received per device."""
    import pyigtl

    counts = [dict.fromkeys(names, 0), dict.fromkeys(names, 0)]

    class Counting(dict):
        def __init__(self, count):
            super().__init__()
            self.count = count

        def __setitem__(self, device, message):
            self.count[device] = self.count.get(device, 0) + 1

    clients = []
    for count in counts:
        client = pyigtl.OpenIGTLinkClient(host="127.0.0.1", port=port, start_now=False)
        client.incoming_messages = Counting(count)
        client.start()
        clients.append(client)
    stop.wait()
    time.sleep(0.5)
    for client in clients:
        client.stop()
    conn.send(counts)


def _fob_host_process(link: str, go, stop, conn) -> None:
    """arreg's FobDriver streaming from the proxy pty from ``go`` (the service is serving: the
    proxy has poses; before the first one it answers "No FBB Data", as a real flock without a
    measurement would) until ``stop``; sends back the readings read."""
    from arreg.tracking.tracker_port import open_tracker

    go.wait(30)
    n = 0
    with open_tracker(link) as host:
        for batch in host.readings():
            n += len(batch)
            if stop.is_set():
                break
        events = len(host.health()["events"])
    conn.send({"readings": n, "events": events})


def _device_on_pty(link: Path, birds: int) -> subprocess.Popen:
    """``arreg emulate fob`` in its own process on a pty at ``link``: the service then reads it through
    pyserial, the real device's path (the in-process sim:// port runs the emulator inside the reads
    the latency is measured over)."""
    proc = subprocess.Popen([sys.executable, "-m", "arreg.app.cli", "emulate", "fob", "--link", str(link), "--lab",
                             "unc-lab", "--birds", str(birds), *([] if birds > 1 else ["--no-ert"])],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    proc.stdout.readline()  # "LINK -> /dev/pts/N": the pty is there
    return proc


def _plus_stand_in(port: int) -> subprocess.Popen:
    """``arreg emulate plus`` in its own process: EMSensorToTracker at the FOB's 103.3 Hz, no jitter."""
    proc = subprocess.Popen([sys.executable, "-m", "arreg.app.cli", "emulate", "plus", "--port", str(port),
                             "--lab", "unc-lab", "--em-rate", "103.3", "--jitter", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    proc.stdout.readline()  # the two igtl:// URLs: it listens
    return proc


def run_once(model: Path, birds: int, seconds: float, work: Path, source: str = "sim") -> dict:
    """One run; ``source`` ``pty-wait-idle`` is ``pty`` with every record confirmed by the idle
    line (``arreg serve --wait-idle``): the baseline of the in-sync acceptance."""
    from arreg.app.serve.service import ServeOptions, Service

    wait_idle = source == "pty-wait-idle"
    source = "pty" if wait_idle else source
    port = _free_port()
    link = str(work / f"fob-{birds}")
    device, tracker_port = None, f"sim://unc-lab?birds={birds}"
    if source == "pty":
        device, tracker_port = _device_on_pty(work / f"device-{birds}", birds), str(work / f"device-{birds}")
    elif source == "igtl":
        plus_port = _free_port()
        device, tracker_port = _plus_stand_in(plus_port), f"igtl://127.0.0.1:{plus_port}/EMSensorToTracker"
    names = ["ReceiverToTracker", "ReceiverToTrackerRaw"] if birds == 1 else \
        [f"Bird{b}ToTracker{s}" for b in range(1, birds + 1) for s in ("", "Raw")]
    ctx = multiprocessing.get_context("spawn")
    stop, go, host_stop = ctx.Event(), ctx.Event(), ctx.Event()
    clients_rx, clients_tx = ctx.Pipe(duplex=False)
    host_rx, host_tx = ctx.Pipe(duplex=False)
    service = Service(ServeOptions(port=tracker_port, model=str(model), igtl_port=port, fob_link=link,
                                   duration_s=seconds, wait_idle=wait_idle))
    children = [ctx.Process(target=_clients_process, args=(port, names, stop, clients_tx), daemon=True),
                ctx.Process(target=_fob_host_process, args=(link, go, host_stop, host_tx), daemon=True)]
    statuses = []
    with service:
        for child in children:
            child.start()
        assert service.server.wait_for_clients(2, timeout_s=30), "the two OpenIGTLink clients did not connect"
        t0 = time.monotonic()

        def on_status(status):
            go.set()
            statuses.append(status)
            if len(statuses) == int(WARMUP_S):  # sustained figures: without the start-up's backlog
                service.latency.restart()
                service.in_service.restart()
            if len(statuses) % 60 == 0:
                print(f"  {status.line()}", flush=True)

        def stop_clients_first(status, _inner=on_status):
            _inner(status)
            if time.monotonic() - t0 > seconds - 1.5:
                host_stop.set()  # the FOB host stops reading before the pty goes away

        summary = service.run(on_status=stop_clients_first)
    stop.set()
    if device is not None:
        device.send_signal(signal.SIGTERM)
        device.wait(10)
    counts = clients_rx.recv() if clients_rx.poll(10) else None
    host = host_rx.recv() if host_rx.poll(10) else None
    for child in children:
        child.join(5)
    rates = [s.readings_per_s for s in statuses if s.t_s > WARMUP_S]
    per_bird = summary.rate_hz / birds
    return {
        "source": source + ("-wait-idle" if wait_idle else ""), "birds": birds, "seconds": summary.duration_s, "readings": summary.readings,
        "outside": summary.outside, "rate_hz": summary.rate_hz, "rate_hz_per_bird": round(per_bird, 2),
        "min_1s_rate_hz": min(rates) if rates else None,
        "latency_ms": summary.latency_ms, "in_service_latency_ms": summary.in_service_latency_ms,
        "igtl": {k: summary.igtl[k] for k in ("connections", "disconnections", "sent", "dropped")},
        "proxy_host_connected_s": next((s.t_s for s in statuses if s.proxy["host_connected"]), None),
        "clients_received": counts, "fob_host": host,
        "proxy": {k: summary.proxy[k] for k in ("published", "records_out", "bytes_dropped", "latency_ms")},
        "source_dropped": summary.source["dropped"], "source_events": summary.source["events"],
        "late_reads": service.source.health().get("late_reads"),
        "meets": {"rate": per_bird >= TARGETS["rate_hz_per_bird"],
                  "p50": summary.latency_ms["p50_ms"] <= TARGETS["p50_ms"],
                  "p99": summary.latency_ms["p99_ms"] <= TARGETS["p99_ms"],
                  # the pty's own: read -> FOB record written, over the proxy's last 4096 records
                  "pty_p50": _pty(summary, "p50") <= TARGETS["p50_ms"],
                  "pty_p99": _pty(summary, "p99") <= TARGETS["p99_ms"]},
    }


def _pty(summary, key: str) -> float:
    return summary.proxy["latency_ms"].get(key, float("inf"))


def _print(r: dict) -> None:
    lat, ins = r["latency_ms"], r["in_service_latency_ms"]
    got = r["clients_received"]
    print(f"{r['source']}: {r['birds']} bird(s), {r['seconds']:.0f} s: {r['readings']} readings ({r['outside']} outside the model), "
          f"{r['rate_hz']:.1f}/s "
          f"({r['rate_hz_per_bird']:.1f} per bird; lowest 1 s {r['min_1s_rate_hz']}); added latency p50 "
          f"{lat['p50_ms']:.2f} ms p99 {lat['p99_ms']:.2f} ms max {lat['max_ms']:.2f} ms (after the driver: "
          f"p50 {ins['p50_ms']:.2f} p99 {ins['p99_ms']:.2f}); read -> FOB record written p50 "
          f"{r['proxy']['latency_ms'].get('p50', float('nan')):.2f} ms p99 {r['proxy']['latency_ms'].get('p99', float('nan')):.2f} ms; dropped {r['igtl']['dropped']} (clients), "
          f"{sum(r['source_dropped'].values())} (source), {r['proxy']['bytes_dropped']} pty bytes; clients got "
          f"{[sum(c.values()) for c in got] if got else '?'} of {2 * r['readings']} messages each ({r['igtl']['connections']} connections); FOB host read "
          f"{r['fob_host']['readings'] if r['fob_host'] else '?'}; meets {r['meets']}", flush=True)


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=DEFAULT_MINUTES,
                        help=f"length of each run (default {DEFAULT_MINUTES}, what make bench runs)")
    parser.add_argument("--birds", type=int, nargs="+", default=[1, 2], help="bird counts to run (default 1 2)")
    parser.add_argument("--source", choices=(*SOURCES, "all"), default="all",
                        help="the device: sim (the in-process sim:// port), pty (arreg emulate fob in its own "
                             "process, read through pyserial as a real Flock), pty-wait-idle (the same with every "
                             "record confirmed by the idle line, arreg serve --wait-idle: the baseline), igtl (arreg "
                             "emulate plus in its own process: one device over OpenIGTLink, one bird), all (default)")
    args = parser.parse_args([] if argv is None else argv)
    results = {"minutes": args.minutes, "targets": TARGETS, "runs": []}
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        model = _model(work)
        for source in (SOURCES if args.source == "all" else (args.source,)):
            for birds in (args.birds if source != "igtl" else [1]):
                r = run_once(model, birds, args.minutes * 60.0, work, source)
                _print(r)
                results["runs"].append(r)
    return results


if __name__ == "__main__":
    import json
    import sys

    print(json.dumps(main(sys.argv[1:]), indent=2, default=float))
