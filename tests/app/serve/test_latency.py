"""The added-latency record: recent p50/p99 over its window, and the whole run's from a histogram."""
import numpy as np
import pytest

from arreg.app.serve.latency import LatencyRecord


def test_recent_percentiles_forget_what_left_the_window():
    record = LatencyRecord(window_s=10.0)
    for k in range(1000):
        record.add(float(k) / 100, 0.010 if k < 500 else 0.001)  # 10 ms for 5 s, then 1 ms
    assert record.recent(9.99)["p99_ms"] == pytest.approx(10.0)  # both halves in the window
    recent = record.recent(15.0)  # from 5 s on: only the 1 ms samples remain
    assert recent["p50_ms"] == recent["p99_ms"] == pytest.approx(1.0) and recent["n"] == 500
    assert record.recent(100.0) == {"p50_ms": None, "p99_ms": None, "n": 0}


def test_overall_percentiles_are_within_one_bin(rng):
    record = LatencyRecord()
    values = rng.gamma(2.0, 0.0002, 5000)
    for t, v in enumerate(values):
        record.add(t * 0.01, v)
    overall = record.overall()
    for key, q in (("p50_ms", 50), ("p99_ms", 99)):
        exact = np.percentile(values, q) * 1e3
        assert exact <= overall[key] + 1e-9 <= exact + 0.0101
    assert overall["max_ms"] == pytest.approx(values.max() * 1e3, abs=1e-3) and overall["n"] == 5000


def test_restart_forgets_the_whole_run_figures_but_not_the_window():
    from arreg.app.serve.latency import LatencyRecord

    record = LatencyRecord(window_s=10.0)
    record.add(1.0, 0.050)  # a start-up backlog
    record.add(2.0, 0.0004)
    record.restart()
    record.add(3.0, 0.0005)
    assert record.overall()["n"] == 1 and record.overall()["max_ms"] == 0.5
    assert record.recent(3.0)["n"] == 3
