"""The whole story on the simulated UNC lab, one function per step (``arreg demo``, ``make demo``).

Steps, in order (each prints its progress on stderr and its time in the summary):

1. ``collect``    12801 samples through the FOB protocol (in-process emulator) with the
                  simulated Faro arm into a crash-safe journal, exported as the interchange CSV;
                  re-running the demo on the same folder resumes the journal. Meanwhile, in a
                  second process: the three independent test sets and the outdoor set (paper
                  §4.4, §4.5, independent seeds) and the camera intrinsics from rendered views.
2. ``loop``       transformation-loop calibration from the journal, errors vs simulator truth.
3. ``correction`` the paper's LUT, the baselines (polynomial, RBF) and the orientation-aware
                  table from the same samples (two at a time in a process pool).
4. ``orientation`` the paper's §4.7 experiment (one position, many orientations) at the volume's
                  centre and a 2x2x2 grid, on the run's simulated lab: orientation and position
                  error against azimuth, elevation and roll, and how much of it orientation explains.
5. ``head-camera`` head-to-camera calibration of the simulated HMD rig from stations whose
                  tracker poses are corrected by the orientation-aware table (the paper's point:
                  a better tracker gives a better auxiliary calibration).
6. ``pipeline``   the see-through pipeline on that same rig, over a head trajectory looking at
                  the fixture, using the calibrated intrinsics and cam2receiver (not the
                  simulator's truth); every variant on the same frames.
7. ``throughput`` the issue's throughput figure: ``lut+vision`` alone with rendering and
                  measurement, no recording, on the same rig and calibration (the ``pipeline``
                  step's fps is that of every variant plus the recordings).
8. ``report``     ``report.html`` and ``metrics.json`` (:func:`arreg.app.report.build.build_report`).

Run directory layout (``runs/demo`` by default; :class:`arreg.app.report.layout.RunLayout`)::

    RUN_DIR/
      demo.json               settings, seeds, per-step wall times, notes (what was skipped and why)
      report.html             self-contained report (figures embedded)
      metrics.json            stable keys, see arreg.app.report.metrics
      figures/*.png           the report's figures
      collection/journal.sqlite  SQLite (WAL) journal, one transaction per sample
      collection/samples.csv  interchange CSV of every committed sample
      loop/loop.json          loop calibration: transforms, residuals, errors vs truth
      loop/aux.json           the estimated auxiliary transforms (arreg collect --aux)
      correction/<method>.npz one model per method (lut, polynomial, rbf-thin-plate, orientation-lut)
      evaluation/test-1.csv .. test-3.csv, outdoors.csv   held-out interchange CSVs
      orientation/study.json  the §4.7 sweeps at several positions (arreg.app.report.orientation)
      camera/intrinsics.json, camera/head_camera.json     (when the camera step ran)
      pipeline/registration_frames.csv, registration.json, comparison.mkv, comparison.mp4, stills/*.png
      throughput/registration.json   lut+vision alone, for the throughput figure

Determinism: every step's seed is derived from ``DemoConfig.seed``; the process pool only
runs steps that share no state, so results do not depend on scheduling.
"""
from __future__ import annotations

import contextlib
import io
import json
import multiprocessing
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path

from arreg.calib.atomic_write import atomic_write
from arreg.app.report.layout import OUTDOORS, TEST_SETS, RunLayout

FULL_METHODS = ("lut", "polynomial", "rbf-thin-plate", "orientation-lut", "orientation-poly")
QUICK_METHODS = ("lut", "polynomial")
# The camera steps calibrate the head rig of `arreg calibrate head-camera --simulate`
# (assets/fixtures/head_rig.toml); the pipeline renders that rig (rig="head") and is fed the
# calibrated intrinsics and cam2receiver, as a real HMD would be.
PIPELINE_RIG_NOTE = ("the pipeline ran on the head-camera tool's rig (assets/fixtures/head_rig.toml) with the "
                     "calibrated intrinsics (camera/intrinsics.json) and cam2receiver (camera/head_camera.json)")
# The best orientation-aware method on held-out data (arreg orientation compare) and on the HMD's
# orientations, which a person holding the Faro arm rarely takes (head-camera stations: 0.29 deg mean
# tracker error after orientation-poly vs 1.06 deg after orientation-lut).
ORIENTATION_METHOD = "orientation-poly"


@dataclass
class DemoConfig:
    """What the demo does. ``quick`` shrinks everything for tests and a first look."""

    out: str = "runs/demo"
    lab: str = "unc-lab"
    outdoor_lab: str = "outdoors"
    samples: int = 12801
    test_samples: int = 300  # per independent set; three sets
    outdoor_samples: int = 350  # ~90 of them fall within 1 m of the transmitter (the paper: 87)
    frames: int = 300
    size: tuple[int, int] = (640, 480)
    seed: int = 1
    methods: tuple[str, ...] = FULL_METHODS
    camera_views: int = 20
    stations: int = 20
    workers: int = 2
    # the §4.7 sweep: positions at the [volume] box's centre and quartiles (per_axis³ + 1), a coarse
    # azimuth x elevation grid at rolls -40, 0, 40 deg (still samples: about a second for all of it)
    orientation_per_axis: int = 2
    orientation_az_step_deg: float = 30.0
    orientation_el_step_deg: float = 20.0
    quick: bool = False

    @classmethod
    def quick_config(cls, **changes) -> "DemoConfig":
        base = {"samples": 1500, "test_samples": 80, "outdoor_samples": 60, "frames": 12,
                "methods": QUICK_METHODS, "camera_views": 8, "stations": 6,
                "orientation_az_step_deg": 45.0, "orientation_el_step_deg": 30.0, "quick": True}
        return cls(**{**base, **changes})

    def seeds(self) -> dict[str, int]:
        s = self.seed
        return {"collect": s, **{name: s + 1000 + k for k, name in enumerate(TEST_SETS)}, OUTDOORS: s + 2000,
                "pipeline": s + 3000, "camera": s + 4000,
                "orientation": s + 5000}


@dataclass
class DemoResult:
    layout: RunLayout
    times_s: dict[str, float] = field(default_factory=dict)
    notes: dict[str, str] = field(default_factory=dict)  # step -> what was skipped or not used, and why
    metrics: dict = field(default_factory=dict)


def run_command(argv: list[str], echo: bool = False) -> str:
    """Run an ``arreg`` sub-command in-process and return its stdout; InputError propagates.

    Its stdout is captured (the demo's own stdout carries only the summary or the JSON);
    ``echo`` copies it to stderr, where the progress goes.
    """
    from arreg.app.cli import build_parser

    args = build_parser().parse_args([str(a) for a in argv])
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        rc = int(args.func(args) or 0)
    if echo:
        sys.stderr.write(out.getvalue())
    if rc != 0:
        raise RuntimeError(f"arreg {' '.join(map(str, argv))} exited with {rc}")
    return out.getvalue()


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
    run_command(argv, echo=True)
    run_command(["collect", "export", layout.journal, "-o", layout.samples_csv], echo=True)


def step_tests(cfg: DemoConfig, layout: RunLayout) -> None:
    """The held-out sets (simulated sessions, independent seeds): three in the lab, one outdoors."""
    seeds = cfg.seeds()
    jobs = [(cfg.lab, cfg.test_samples, name) for name in TEST_SETS] + [(cfg.outdoor_lab, cfg.outdoor_samples, OUTDOORS)]
    for lab, n, name in jobs:
        run_command(["sim", "collect", "--lab", lab, "--samples", n, "--seed", seeds[name], "--quiet",
                     "-o", layout.test_set(name)])


def step_loop(cfg: DemoConfig, layout: RunLayout) -> dict:
    """Loop calibration on the journal's samples; loop.json holds the command's JSON report."""
    text = run_command(["loop", "calibrate", layout.journal, "--lab", cfg.lab, "-o", layout.aux_json, "--json"])
    report = json.loads(text)
    _write_json(layout.loop_json, report)
    return report


def _build_one(method: str, samples, provenance: dict, out: str) -> str:
    from arreg.calib.correction import build_model, save_model

    save_model(build_model(method, samples, provenance=provenance), out)
    return method


def _one_numba_thread() -> None:
    import numba

    numba.set_num_threads(1)


def step_correction(cfg: DemoConfig, layout: RunLayout, pool: ProcessPoolExecutor | None) -> None:
    """Every method from the same samples; the CSV is read once, models are built in parallel."""
    from arreg.calib.correction.provenance import provenance_of
    from arreg.calib.readings_csv import read_readings
    from arreg.calib.samples import summarize_samples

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


def step_orientation(cfg: DemoConfig, layout: RunLayout) -> None:
    """The §4.7 sweeps at several positions on the run's simulated lab, to ``orientation/study.json``."""
    from arreg.app.studies import orientation_dependence as st
    from arreg.app.report.orientation import write_study
    from arreg.tracking.resources import lab_path
    from arreg.tracking.sim.lab import Lab

    lab = Lab.from_toml(lab_path(cfg.lab))
    angles = st.orientation_grid(cfg.orientation_az_step_deg, cfg.orientation_el_step_deg)
    positions = st.study_positions(lab, cfg.orientation_per_axis)
    seed = cfg.seeds()["orientation"]
    studies = st.fixed_position_study(lab, positions, angles, seed=seed)
    settings = {"per_axis": cfg.orientation_per_axis, "az_step_deg": cfg.orientation_az_step_deg,
                "el_step_deg": cfg.orientation_el_step_deg, "rolls_deg": sorted(set(angles[:, 2].tolist()))}
    write_study(layout.orientation_study_json, lab, studies, seed, settings)


def step_intrinsics(cfg: DemoConfig, layout: RunLayout) -> None:
    """Camera intrinsics from rendered views of the board (``arreg calibrate camera --simulate``)."""
    layout.intrinsics_json.parent.mkdir(parents=True, exist_ok=True)
    run_command(["calibrate", "camera", "--simulate", "--frames", cfg.camera_views, "--seed", cfg.seeds()["camera"],
                 "-o", layout.intrinsics_json])


def step_head_camera(cfg: DemoConfig, layout: RunLayout) -> None:
    """Head-to-camera from simulated stations, tracker poses corrected by the best model built."""
    aware = layout.model(ORIENTATION_METHOD)
    model = aware if aware.is_file() else layout.model("lut")  # --quick builds no orientation-aware table
    argv = ["calibrate", "head-camera", "--simulate", "--lab", cfg.lab, "--camera", layout.intrinsics_json,
            "--correction", model, "--stations", cfg.stations, "--seed", cfg.seeds()["camera"],
            "-o", layout.head_camera_json]
    run_command(argv + (["--no-loo"] if cfg.quick else []))


def _side_steps(cfg: DemoConfig, layout: RunLayout) -> dict[str, float]:
    """What needs nothing from the collection, run on the other core while it collects."""
    times = {}
    steps = [("tests", step_tests), ("intrinsics", step_intrinsics)]
    for name, fn in steps:
        t0 = time.perf_counter()
        fn(cfg, layout)
        times[name] = time.perf_counter() - t0
    return times


THROUGHPUT_FRAMES = 90


def _pipeline_config(cfg: DemoConfig, layout: RunLayout, variants: list[str], n_frames: int, **kw):
    from arreg.app.pipeline.config import PipelineConfig

    models = {m: str(layout.model(m)) for m in ("lut", ORIENTATION_METHOD) if layout.model(m).is_file()}
    return PipelineConfig.simulated(lab=cfg.lab, camera=str(layout.intrinsics_json),
                                    cam2receiver=str(layout.head_camera_json), rig="head", models=models,
                                    variants=variants, n_frames=n_frames, size=cfg.size,
                                    seed=cfg.seeds()["pipeline"], **kw)


def step_throughput(cfg: DemoConfig, layout: RunLayout) -> dict:
    """``lut+vision`` alone (rendering and measurement, no recording): issue 6's throughput figure."""
    from arreg.app.pipeline.run import run_pipeline

    config = _pipeline_config(cfg, layout, ["lut+vision"], min(THROUGHPUT_FRAMES, cfg.frames), record=False)
    return run_pipeline(config, layout.throughput, show_progress=False)


def step_pipeline(cfg: DemoConfig, layout: RunLayout, show_progress: bool = True) -> dict:
    """The see-through pipeline over the rig's head trajectory, every variant on the same frames."""
    from arreg.app.pipeline.run import run_pipeline

    # raw+vision is the paper's Figure 2a (FOB position, landmark orientation), lut+vision its 2b;
    # the orientation-aware table runs alone to show what it does without landmarks.
    aware = [ORIENTATION_METHOD, f"{ORIENTATION_METHOD}+vision"] if layout.model(ORIENTATION_METHOD).is_file() else []
    variants = ["raw", "raw+vision", "lut", "lut+vision", *aware, "truth"]
    return run_pipeline(_pipeline_config(cfg, layout, variants, cfg.frames), layout.pipeline, show_progress=show_progress)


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
    # spawn, not fork: the caller may already hold GL contexts and threads (a second run in one
    # process, a test session) that a forked child would inherit half-locked.
    # One numba thread per worker: the pool already uses the cores, and threaded LUT batches
    # (>= 32768 readings) in every worker would oversubscribe them.
    with ProcessPoolExecutor(max_workers=cfg.workers, mp_context=multiprocessing.get_context("spawn"),
                             initializer=_one_numba_thread) as pool:
        side = pool.submit(_side_steps, cfg, layout)
        timed("collect", step_collect, cfg, layout, show_progress)
        times.update({f"{k} (beside collect)": v for k, v in side.result().items()})
        timed("loop", step_loop, cfg, layout)
        timed("correction", step_correction, cfg, layout, pool if cfg.workers > 1 else None)
        timed("orientation", step_orientation, cfg, layout)
        timed("head-camera", step_head_camera, cfg, layout)
        timed("pipeline", step_pipeline, cfg, layout, show_progress)
        timed("throughput", step_throughput, cfg, layout)
    result.notes["camera"] = PIPELINE_RIG_NOTE
    summary = {"config": asdict(cfg), "seeds": cfg.seeds(), "times_s": times, "notes": result.notes}
    _write_json(layout.demo_json, summary)
    report = timed("report", build_report, layout.root, show_progress)
    times["total"] = time.perf_counter() - t_start
    _write_json(layout.demo_json, summary)
    result.metrics = report.metrics
    return result
