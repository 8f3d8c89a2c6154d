"""The machine's load around a timed measurement, and whether the measurement was fair.

A throughput figure measured while other jobs hold the cores says how busy the machine was,
not how fast the pipeline is. The demo records the load average before and after the throughput
measurement (``throughput/load.json``, :func:`load_record`), retries once when the machine was
busy, and the report then judges the real-time target only on a fair measurement
(:mod:`arreg.app.report.targets`).
"""
from __future__ import annotations

import os


def cores() -> int:
    """Cores this process may run on (the affinity mask where the OS has one)."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def load_average() -> list[float]:
    """The 1-, 5- and 15-minute load averages (runnable processes, ours included); [] where unknown."""
    try:
        return [round(v, 2) for v in os.getloadavg()]
    except (AttributeError, OSError):
        return []


def busy(load_1min: float, n_cores: int) -> bool:
    """True when other jobs wanted more cores than the measurement left them.

    The 1-minute load counts runnable processes, ours included. With ``k`` of them ours (the
    measurement, plus the demo's side process while it still runs), the others' share is
    ``load_1min - k`` and the cores we left them ``n_cores - k``; the measurement was fair when
    the one fits in the other, whatever ``k``: when every runnable process had a core.
    """
    return load_1min > n_cores


def load_record(before: list[float], after: list[float], own_processes: int) -> dict:
    """``{"cores", "own_processes", "load_before", "load_after", "load_1min", "busy"}``: the
    larger 1-minute load of the two is judged (the average lags by up to a minute either way)."""
    n = cores()
    ones = [v[0] for v in (before, after) if v]
    worst = max(ones) if ones else None
    return {"cores": n, "own_processes": own_processes, "load_before": before, "load_after": after,
            "load_1min": worst, "busy": worst is not None and busy(worst, n)}
