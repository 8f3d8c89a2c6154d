"""The latency the service adds: a reading's bytes read -> its messages written.

One sample per reading: ``(t_done_s, latency_s)`` on the host monotonic clock. The record
keeps the samples of the last ``window_s`` seconds (p50/p99 over them for the status line)
and, for the final summary, every sample's histogram in 10 us bins up to 100 ms (beyond is
counted as the last bin), so a 10-minute run's percentiles cost neither memory nor time.
"""
from __future__ import annotations

import threading
from collections import deque

import numpy as np

BIN_S = 10e-6
N_BINS = 10_000  # 10 us x 10,000 = 100 ms


class LatencyRecord:
    """Added latency per reading (seconds), thread-safe: the loop adds, the status reads."""

    def __init__(self, window_s: float = 10.0):
        self.window_s = float(window_s)
        self._recent: deque[tuple[float, float]] = deque()
        self._histogram = np.zeros(N_BINS, dtype=np.int64)
        self._lock = threading.Lock()
        self.count = 0
        self.max_s = 0.0

    def add(self, t_done_s: float, latency_s: float) -> None:
        with self._lock:
            self._recent.append((t_done_s, latency_s))
            horizon = t_done_s - self.window_s
            while self._recent and self._recent[0][0] < horizon:
                self._recent.popleft()
            self._histogram[min(max(int(latency_s / BIN_S), 0), N_BINS - 1)] += 1
            self.count += 1
            if latency_s > self.max_s:
                self.max_s = latency_s

    def restart(self) -> None:
        """Forget the whole-run figures (the window keeps going): a benchmark's warm-up ends."""
        with self._lock:
            self._histogram[:] = 0
            self.count, self.max_s = 0, 0.0

    def recent(self, now_s: float) -> dict:
        """p50/p99 (ms) of the samples of the last ``window_s`` seconds before ``now_s``
        (None without samples), and how many there were."""
        with self._lock:
            horizon = now_s - self.window_s
            values = np.array([lat for t, lat in self._recent if t >= horizon])
        if not len(values):
            return {"p50_ms": None, "p99_ms": None, "n": 0}
        p50, p99 = np.percentile(values, [50, 99]) * 1e3
        return {"p50_ms": round(float(p50), 4), "p99_ms": round(float(p99), 4), "n": int(len(values))}

    def overall(self) -> dict:
        """p50/p99/max (ms) over every sample since the start (from the 10 us histogram:
        each percentile is its bin's upper edge, i.e. rounded up by at most 10 us)."""
        with self._lock:
            hist, count, top = self._histogram.copy(), self.count, self.max_s
        if not count:
            return {"p50_ms": None, "p99_ms": None, "max_ms": None, "n": 0}
        cumulative = np.cumsum(hist)

        def upper_edge(fraction: float) -> float:
            return round(float((np.searchsorted(cumulative, fraction * count) + 1) * BIN_S * 1e3), 3)

        return {"p50_ms": upper_edge(0.5), "p99_ms": upper_edge(0.99), "max_ms": round(top * 1e3, 3), "n": count}
