"""The whole story on the simulated UNC lab, one function per step (``arreg demo``, ``make demo``).

Steps, in order (each prints its progress on stderr and its time in the summary):

1. ``collect``   12801 samples through the FOB protocol (in-process emulator) with the
                 simulated Faro arm into a crash-safe journal, exported as the interchange CSV;
                 re-running the demo on the same folder resumes the journal.
2. ``loop``      transformation-loop calibration from the journal, errors vs simulator truth.
3. ``tests``     three independent test sets and the outdoor set (paper §4.4, §4.5); run in
                 a second process while ``collect`` runs (independent, separately seeded).
4. ``correction`` the paper's LUT, the baselines (polynomial, RBF) and the orientation-aware
                 table, built from the same samples (two at a time in a process pool).
5. ``camera``    camera intrinsics and head-to-camera via ``arreg calibrate`` when that command
                 exists; otherwise skipped (the pipeline then uses the simulator's camera and
                 rig) and the report says so.
6. ``pipeline``  the see-through pipeline over a head trajectory looking at the fixture.
7. ``report``    ``report.html`` and ``metrics.json`` (:func:`app.report.build.build_report`).

Run directory layout (``runs/demo`` by default; :class:`app.report.layout.RunLayout`)::

    RUN_DIR/
      demo.json               settings, seeds, per-step wall times, skipped steps
      report.html             self-contained report (figures embedded)
      metrics.json            stable keys, see app.report.metrics
      figures/*.png           the report's figures
      collection/journal.sqlite  SQLite (WAL) journal, one transaction per sample
      collection/samples.csv  interchange CSV of every committed sample
      loop/loop.json          loop calibration: transforms, residuals, errors vs truth
      loop/aux.json           the estimated auxiliary transforms (arreg collect --aux)
      correction/<method>.npz one model per method (lut, polynomial, rbf-thin-plate, orientation-lut)
      evaluation/test-1.csv .. test-3.csv, outdoors.csv   held-out interchange CSVs
      camera/intrinsics.json, camera/head_camera.json     (when the camera step ran)
      pipeline/registration_frames.csv, registration.json, comparison.mkv, comparison.mp4, stills/*.png

Determinism: every step's seed is derived from ``DemoConfig.seed``; the process pool only
runs steps that share no state, so results do not depend on scheduling.
"""
from __future__ import annotations

import contextlib
import io
import json
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path

from calib.atomic_write import atomic_write
from app.report.layout import OUTDOORS, TEST_SETS, RunLayout

FULL_METHODS = ("lut", "polynomial", "rbf-thin-plate", "orientation-lut")
QUICK_METHODS = ("lut", "polynomial")
ORIENTATION_METHOD = "orientation-lut"  # the best orientation-aware method on held-out data (arreg orientation compare)


@dataclass
class DemoConfig:
    """What the demo does. ``quick`` shrinks everything for tests and a first look."""

    out: str = "runs/demo"
    lab: str = "unc-lab"
    outdoor_lab: str = "outdoors"
    samples: int = 12801
    test_samples: int = 300  # per independent set; three sets
    outdoor_samples: int = 120
    frames: int = 300
    size: tuple[int, int] = (640, 480)
    seed: int = 1
    methods: tuple[str, ...] = FULL_METHODS
    workers: int = 2
    quick: bool = False

    @classmethod
    def quick_config(cls, **changes) -> "DemoConfig":
        base = {"samples": 1500, "test_samples": 80, "outdoor_samples": 60, "frames": 12, "size": (320, 240),
                "methods": QUICK_METHODS, "quick": True}
        return cls(**{**base, **changes})

    def seeds(self) -> dict[str, int]:
        s = self.seed
        return {"collect": s, **{name: s + 1000 + k for k, name in enumerate(TEST_SETS)}, OUTDOORS: s + 2000,
                "pipeline": s + 3000}


@dataclass
class DemoResult:
    layout: RunLayout
    times_s: dict[str, float] = field(default_factory=dict)
    skipped: dict[str, str] = field(default_factory=dict)
    metrics: dict = field(default_factory=dict)


def run_command(argv: list[str], capture: bool = False) -> str:
    """Run an ``arreg`` sub-command in-process; InputError propagates (no exit codes to lose)."""
    from app.cli import build_parser

    args = build_parser().parse_args([str(a) for a in argv])
    out = io.StringIO()
    with contextlib.redirect_stdout(out) if capture else contextlib.nullcontext():
        rc = int(args.func(args) or 0)
    if rc != 0:
        raise RuntimeError(f"arreg {' '.join(map(str, argv))} exited with {rc}")
    return out.getvalue()


def has_command(name: str) -> bool:
    from app.cli import build_parser

    sub = next(a for a in build_parser()._subparsers._group_actions if a.dest == "command")
    return name in sub.choices


def _write_json(path: Path, value: dict) -> None:
    with atomic_write(path, "w", encoding="utf-8") as handle:
        json.dump(value, handle, indent=2, default=str)
        handle.write("\n")


# --- steps -------------------------------------------------------------------------------------

def step_collect(cfg: DemoConfig, layout: RunLayout, show_progress: bool = True) -> None:
    """Collect through the FOB protocol into the journal (resuming one that is there), then export."""
    layout.collection.mkdir(parents=True, exist_ok=True)
    argv = ["collect", "--lab", cfg.lab, "--samples", cfg.samples, "--journal", layout.journal,
            "--seed", cfg.seeds()["collect"]]
    if layout.journal.exists():
        argv.append("--resume")
    if not show_progress:
        argv.append("--no-progress")
    run_command(argv)
    run_command(["collect", "export", layout.journal, "-o", layout.samples_csv])


def step_tests(cfg: DemoConfig, layout: RunLayout) -> None:
    """The held-out sets (simulated sessions, independent seeds): three in the lab, one outdoors."""
    seeds = cfg.seeds()
    jobs = [(cfg.lab, cfg.test_samples, name) for name in TEST_SETS] + [(cfg.outdoor_lab, cfg.outdoor_samples, OUTDOORS)]
    for lab, n, name in jobs:
        run_command(["sim", "collect", "--lab", lab, "--samples", n, "--seed", seeds[name], "--quiet",
                     "-o", layout.test_set(name)], capture=True)


def step_loop(cfg: DemoConfig, layout: RunLayout) -> dict:
    """Loop calibration on the journal's samples; loop.json holds the command's JSON report."""
    text = run_command(["loop", "calibrate", layout.journal, "--lab", cfg.lab, "-o", layout.aux_json, "--json"],
                       capture=True)
    report = json.loads(text)
    _write_json(layout.loop_json, report)
    return report


def _build_one(method: str, samples, provenance: dict, out: str) -> str:
    from calib.correction import build_model, save_model

    save_model(build_model(method, samples, provenance=provenance), out)
    return method


def step_correction(cfg: DemoConfig, layout: RunLayout, pool: ProcessPoolExecutor | None) -> None:
    """Every method from the same samples; the CSV is read once, models are built in parallel."""
    from calib.correction.provenance import provenance_of
    from calib.readings_csv import read_readings
    from calib.samples import summarize_samples

    readings = read_readings(layout.samples_csv)
    samples = summarize_samples(readings, str(layout.samples_csv))
    prov = provenance_of(layout.samples_csv, readings)
    layout.correction.mkdir(parents=True, exist_ok=True)
    jobs = [(m, samples, prov, str(layout.model(m))) for m in cfg.methods]
    if pool is None:
        for job in jobs:
            _build_one(*job)
    else:
        for f in [pool.submit(_build_one, *job) for job in jobs]:
            f.result()


def step_camera(cfg: DemoConfig, layout: RunLayout) -> str | None:
    """Intrinsics and head-to-camera with ``arreg calibrate``; returns why it was skipped, if it was."""
    if not has_command("calibrate"):
        return "`arreg calibrate` is not available in this build: the pipeline used the simulator's camera and rig"
    cam = layout.intrinsics_json.parent
    cam.mkdir(parents=True, exist_ok=True)
    run_command(["calibrate", "camera", "--sim", cfg.lab, "-o", layout.intrinsics_json], capture=True)
    run_command(["calibrate", "head-camera", "--sim", cfg.lab, "--camera", layout.intrinsics_json,
                 "--model", layout.model("lut"), "-o", layout.head_camera_json], capture=True)
    return None


def step_pipeline(cfg: DemoConfig, layout: RunLayout, show_progress: bool = True) -> dict:
    """The see-through pipeline over the rig's head trajectory, every variant on the same frames."""
    from app.pipeline.config import PipelineConfig
    from app.pipeline.run import run_pipeline

    camera = str(layout.intrinsics_json) if layout.intrinsics_json.is_file() else None
    head = str(layout.head_camera_json) if layout.head_camera_json.is_file() else None
    # raw+vision is the paper's Figure 2a (FOB position, landmark orientation), lut+vision its 2b;
    # the orientation-aware table runs alone to show what it does without landmarks.
    models = {m: str(layout.model(m)) for m in ("lut", ORIENTATION_METHOD) if layout.model(m).is_file()}
    variants = ["raw", "raw+vision", "lut", "lut+vision", *([ORIENTATION_METHOD] if ORIENTATION_METHOD in models else []),
                "truth"]
    config = PipelineConfig.simulated(lab=cfg.lab, camera=camera, cam2receiver=head, board2world=head,
                                      models=models, variants=variants, n_frames=cfg.frames,
                                      size=cfg.size, seed=cfg.seeds()["pipeline"])
    return run_pipeline(config, layout.pipeline, show_progress=show_progress)


def run_demo(cfg: DemoConfig, show_progress: bool = True, log=print) -> DemoResult:
    """Every step in order, timed; writes ``demo.json`` and the report; returns times and metrics."""
    from app.report.build import build_report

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
    with ProcessPoolExecutor(max_workers=cfg.workers) as pool:
        # The held-out sets need nothing from the collection: make them on the other core meanwhile.
        t0 = time.perf_counter()
        tests = pool.submit(step_tests, cfg, layout)
        timed("collect", step_collect, cfg, layout, show_progress)
        tests.result()
        times["tests (overlapped with collect)"] = time.perf_counter() - t0
        timed("loop", step_loop, cfg, layout)
        timed("correction", step_correction, cfg, layout, pool if cfg.workers > 1 else None)
    skipped = timed("camera", step_camera, cfg, layout)
    if skipped:
        result.skipped["camera"] = skipped
        log(f"   camera: skipped — {skipped}")
    timed("pipeline", step_pipeline, cfg, layout, show_progress)
    _write_json(layout.demo_json, {"config": asdict(cfg), "seeds": cfg.seeds(), "times_s": times,
                                   "skipped": result.skipped})
    report = timed("report", build_report, layout.root, show_progress)
    times["total"] = time.perf_counter() - t_start
    _write_json(layout.demo_json, {"config": asdict(cfg), "seeds": cfg.seeds(), "times_s": times,
                                   "skipped": result.skipped})
    result.metrics = report.metrics
    return result
