"""The status line the service prints once a second (stderr; ``--json``: one JSON object a line).

``arreg serve: 103 readings/s, latency p50 0.81 ms p99 1.90 ms, 2 OpenIGTLink clients,
0 dropped, proxy host connected, source ok (1 event, last: server-lost, back after 2.03 s)``

A :class:`StatusTicker` thread takes a :class:`Status` snapshot every ``period_s`` whatever
the source does, so a source that stops sending shows as 0 readings/s and a ``lost`` event
rather than a silent terminal.
"""
from __future__ import annotations

import json
import threading
from dataclasses import asdict, dataclass, field
from typing import Callable


@dataclass(frozen=True)
class Status:
    """One status snapshot.

    t_s : seconds since serving started.
    readings_per_s : readings served in the last period, per second.
    readings : served since the start; ``outside``: of them, outside the model's support.
    latency_ms : ``p50_ms``/``p99_ms`` (and ``n``) of the added latency over the recent window:
        bytes read -> OpenIGTLink messages written (the proxy's, -> FOB record written, is its
        ``proxy.latency_ms``).
    igtl : the OpenIGTLink server's counters (clients, dropped, ignored_messages ...).
    proxy : the Flock of Birds proxy's counters, or None without ``--fob-link``.
    source : ``state`` (``ok``; ``lost``: its last event is not recovered yet; ``waiting``:
        nothing read yet), ``events`` (how many recovery events so far), ``last_event`` (the
        latest, a JSON dict, or None) and ``dropped`` (readings it never passed on, by reason).
    """

    t_s: float
    readings_per_s: float
    readings: int
    outside: int
    latency_ms: dict
    igtl: dict
    proxy: dict | None
    source: dict = field(default_factory=dict)

    def to_json(self) -> dict:
        return asdict(self)

    def line(self) -> str:
        lat = self.latency_ms
        latency = ("latency -" if lat.get("p50_ms") is None
                   else f"latency p50 {lat['p50_ms']:.2f} ms p99 {lat['p99_ms']:.2f} ms")
        clients = self.igtl.get("clients", 0)
        dropped = self.igtl.get("dropped", 0)
        source_dropped = sum(self.source.get("dropped", {}).values())
        drops = f"{dropped} dropped" + (f" ({source_dropped} by the source)" if source_dropped else "")
        parts = [f"{self.readings_per_s:.0f} readings/s", latency,
                 f"{clients} OpenIGTLink client{'s' if clients != 1 else ''}", drops]
        if self.outside:
            parts.append(f"{self.outside} outside the model (served raw)")
        if self.proxy is not None:
            host = "proxy host connected" if proxy_host_connected(self.proxy) else "proxy host not connected"
            pty = self.proxy.get("latency_ms", {})
            if pty.get("p50") is not None:
                host += f" (pty latency p50 {pty['p50']:.2f} ms p99 {pty['p99']:.2f} ms)"
            parts.append(host)
        parts.append(source_text(self.source))
        return "arreg serve: " + ", ".join(parts)


def proxy_host_connected(stats: dict) -> bool:
    return bool(stats.get("host_connected", False))


def source_text(source: dict) -> str:
    events, last = source.get("events", 0), source.get("last_event")
    text = f"source {source.get('state', 'ok')}"
    if last:
        back = last.get("first_record_t_s")
        gap = last.get("gap_s")
        how = "not back yet" if back is None else (f"back after {gap:.2f} s" if gap is not None else "back")
        text += f" ({events} event{'s' if events != 1 else ''}, last: {last.get('kind')}, {how})"
    return text


def source_status(health: dict, readings: int) -> dict:
    """The ``source`` part of a :class:`Status` from the tracker's ``health()``."""
    events = health.get("events", [])
    last = events[-1] if events else None
    lost = last is not None and last.get("first_record_t_s") is None and last.get("kind") != "resync"
    return {"state": "lost" if lost else ("ok" if readings else "waiting"), "events": len(events),
            "last_event": last, "dropped": dict(health.get("dropped", {}))}


def status_json_line(status: Status) -> str:
    return json.dumps(status.to_json(), sort_keys=True)


class StatusTicker:
    """Calls ``report(snapshot())`` every ``period_s`` on a daemon thread until :meth:`stop`."""

    def __init__(self, snapshot: Callable[[], Status], report: Callable[[Status], None], period_s: float = 1.0):
        self._snapshot, self._report, self.period_s = snapshot, report, period_s
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="serve status", daemon=True)

    def start(self) -> "StatusTicker":
        self._thread.start()
        return self

    def _run(self) -> None:
        while not self._stop.wait(self.period_s):
            self._report(self._snapshot())

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
