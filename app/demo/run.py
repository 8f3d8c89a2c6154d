"""Run the demo's steps in order, timed, and write ``demo.json`` and the report."""
from __future__ import annotations

import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field
from datetime import datetime, timezone

from arreg.app.demo import steps
from arreg.app.demo.config import DemoConfig
from arreg.app.demo.load import load_average
from arreg.app.report.layout import RunLayout
from arreg.app.report.provenance import machine
from arreg.calib.json_output import write_json

# The camera steps calibrate the head rig of `arreg calibrate head-camera --simulate`
# (assets/fixtures/head_rig.toml); the pipeline renders that rig (rig="head") and is fed the
# calibrated intrinsics and cam2receiver, as a real HMD would be.
PIPELINE_RIG_NOTE = ("the pipeline ran on the head-camera tool's rig (assets/fixtures/head_rig.toml) with the "
                     "calibrated intrinsics (camera/intrinsics.json) and cam2receiver (camera/head_camera.json)")


@dataclass
class DemoResult:
    """Where the run is, each step's wall time, notes (step -> what was skipped or not used, and
    why) and the report's metrics."""

    layout: RunLayout
    times_s: dict[str, float] = field(default_factory=dict)
    notes: dict[str, str] = field(default_factory=dict)
    metrics: dict = field(default_factory=dict)

    def to_json(self) -> dict:
        """Paths, times, notes and the report's targets (``arreg demo --json``)."""
        return {"report": str(self.layout.report_html), "metrics": str(self.layout.metrics_json),
                "times_s": self.times_s, "notes": self.notes, "targets": self.metrics.get("targets", {})}


def _one_numba_thread() -> None:
    import numba

    numba.set_num_threads(1)


def _side_steps(cfg: DemoConfig, layout: RunLayout) -> dict[str, float]:
    """What needs nothing from the collection, run on the other core while it collects."""
    times = {}
    for name, fn in (("tests", steps.step_tests), ("intrinsics", steps.step_intrinsics)):
        t0 = time.perf_counter()
        fn(cfg, layout)
        times[name] = time.perf_counter() - t0
    return times


def _timed_side(fn, *a):
    """``fn(*a)`` and its wall time (s), in a pool worker."""
    t0 = time.perf_counter()
    return fn(*a), time.perf_counter() - t0


class _Pending:
    """A pool future of :func:`_timed_side`: ``result()`` gives the value, ``seconds`` its time."""

    def __init__(self, future):
        self.future, self.seconds = future, float("nan")

    def result(self):
        value, self.seconds = self.future.result()
        return value


def run_demo(cfg: DemoConfig, show_progress: bool = True, log=print) -> DemoResult:
    """Every step in order, timed; writes ``demo.json`` and the report; returns times and metrics."""
    from arreg.app.report.build import build_report

    layout = RunLayout.at(cfg.out)
    layout.root.mkdir(parents=True, exist_ok=True)
    result = DemoResult(layout)
    times = result.times_s

    def timed(name: str, fn, *a):
        log(f"== {name}")
        t0 = time.perf_counter()
        value = fn(*a)
        times[name] = time.perf_counter() - t0
        log(f"   {name}: {times[name]:.1f} s")
        return value

    t_start = time.perf_counter()
    started = {"started_utc": datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
               "machine": {**machine(), "load_at_start": load_average()}}
    # spawn, not fork: the caller may already hold GL contexts and threads (a second run in one
    # process, a test session) that a forked child would inherit half-locked.
    # One numba thread per worker: the pool already uses the cores, and threaded LUT batches
    # (>= 32768 readings) in every worker would oversubscribe them.
    with ProcessPoolExecutor(max_workers=cfg.workers, mp_context=multiprocessing.get_context("spawn"),
                             initializer=_one_numba_thread) as pool:
        side = pool.submit(_side_steps, cfg, layout)
        timed("collect", steps.step_collect, cfg, layout, show_progress)
        times.update({f"{k} (beside collect)": v for k, v in side.result().items()})
        timed("loop", steps.step_loop, cfg, layout)
        timed("correction", steps.step_correction, cfg, layout, pool if cfg.workers > 1 else None)
        # the distortion flag's run needs only the lut model: on the other core from here on
        flag = pool.submit(_timed_side, steps.step_distortion_run, cfg, layout)
        timed("orientation", steps.step_orientation, cfg, layout)
        timed("head-camera", steps.step_head_camera, cfg, layout)
        timed("pipeline", steps.step_pipeline, cfg, layout, show_progress)
        # the distortion run is the demo's own load on the other core while it lasts
        timed("throughput", steps.step_throughput, cfg, layout, lambda: 1 + (not flag.done()))
        flag_done = _Pending(flag)
        timed("trust", steps.step_trust, cfg, layout, flag_done)
        times["distortion run (beside the steps after correction)"] = flag_done.seconds
    result.notes["camera"] = PIPELINE_RIG_NOTE
    summary = {"config": asdict(cfg), "seeds": cfg.seeds(), **started, "times_s": times, "notes": result.notes}
    write_json(layout.demo_json, summary)
    report = timed("report", build_report, layout.root, show_progress)
    times["total"] = time.perf_counter() - t_start
    write_json(layout.demo_json, summary)
    result.metrics = report.metrics
    return result
