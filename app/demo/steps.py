"""The demo's steps, each a function of the configuration and the run's layout (see :mod:`arreg.app.demo`).

The calibration steps call the library's workflows (:mod:`arreg.app.calibration`) and record in
each result's provenance the ``arreg`` command line that makes the same file.
"""
from __future__ import annotations

import sys
from concurrent.futures import ProcessPoolExecutor

from arreg.app.demo.config import ORIENTATION_METHOD, POSITION_ONLY_METHODS, THROUGHPUT_FRAMES, DemoConfig
from arreg.app.report.layout import OUTDOORS, TEST_SETS, RunLayout
from arreg.calib.json_output import write_json


def _note(message: str) -> None:
    """Progress goes to stderr: the demo's stdout carries only the summary or the JSON."""
    print(message, file=sys.stderr)


def _command_line(*argv) -> str:
    """The ``arreg`` command line that makes what a step made, for the result's provenance."""
    return " ".join(["arreg", *map(str, argv)])


def _fixture(cfg: DemoConfig):
    """The board of the calibration steps (``cfg.fixture``, or the packaged one)."""
    from arreg.tracking.landmarks.layout import DEFAULT_FIXTURE, load_fixture

    return load_fixture(cfg.fixture or DEFAULT_FIXTURE)


def _fixture_args(cfg: DemoConfig) -> list:
    return ["--fixture", cfg.fixture] if cfg.fixture else []


def step_collect(cfg: DemoConfig, layout: RunLayout, show_progress: bool = True) -> None:
    """Collect through the FOB protocol into the journal (resuming one that is there), then export."""
    from arreg.app.collection.export import export_journal
    from arreg.app.collection.run import run_collection

    layout.collection.mkdir(parents=True, exist_ok=True)
    collected = run_collection(layout.journal, cfg.samples, resume=layout.journal.exists(), lab=cfg.lab,
                               seed=cfg.seeds()["collect"], show_progress=show_progress)
    _note(collected.line())
    _note(export_journal(layout.journal, layout.samples_csv).line())


def step_tests(cfg: DemoConfig, layout: RunLayout) -> None:
    """The held-out sets (simulated sessions, independent seeds): three in the lab, one outdoors."""
    from arreg.app.simulated_lab.session_csv import collect_session_csv

    seeds = cfg.seeds()
    jobs = [(cfg.lab, cfg.test_samples, name) for name in TEST_SETS] + [(cfg.outdoor_lab, cfg.outdoor_samples, OUTDOORS)]
    for lab, n, name in jobs:
        _note(collect_session_csv(layout.test_set(name), n, lab=lab, seed=seeds[name]).line())


def step_loop(cfg: DemoConfig, layout: RunLayout) -> dict:
    """Loop calibration on the journal's samples: ``loop/aux.json`` and the report in ``loop/loop.json``."""
    from arreg.app.calibration.loop import calibrate_loop, journal_samples

    result = calibrate_loop(journal_samples(layout.journal, cfg.lab))
    result.save(layout.aux_json)
    report = result.to_json()
    write_json(layout.loop_json, report)
    return report


def _build_one(method: str, samples, provenance: dict, out: str) -> str:
    from arreg.calib.correction import build_model, save_model

    save_model(build_model(method, samples, provenance=provenance), out)
    return method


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
    """The §4.7 sweeps at several positions on the run's simulated lab, to ``orientation/study.json``,
    and the methods on the random and the orientation split, to ``orientation/splits.json`` beside it."""
    from arreg.app.report.orientation import splits_json_path, write_study
    from arreg.app.studies.orientation_results import compare_splits, sweep_positions
    from arreg.tracking.resources import lab_path
    from arreg.tracking.sim.lab import Lab

    lab = Lab.from_toml(lab_path(cfg.lab))
    seed = cfg.seeds()["orientation"]
    sweeps = sweep_positions(lab, cfg.orientation_per_axis, cfg.orientation_az_step_deg, cfg.orientation_el_step_deg,
                             seed=seed)
    settings = {"per_axis": cfg.orientation_per_axis, "az_step_deg": cfg.orientation_az_step_deg,
                "el_step_deg": cfg.orientation_el_step_deg,
                "rolls_deg": sorted(set(sweeps.studies[0].angles_deg[:, 2].tolist()))}
    write_study(layout.orientation_study_json, lab, sweeps.studies, seed, settings)
    # the run's methods beyond position-only ones (--quick builds none: the best orientation-aware one)
    aware = [m for m in cfg.methods if m not in POSITION_ONLY_METHODS] or [ORIENTATION_METHOD]
    splits = compare_splits(lab, lab, cfg.split_train_samples, cfg.split_test_samples, aware, seed=seed)
    write_json(splits_json_path(layout.orientation_study_json), {"seed": seed, **splits.to_json()})


def step_intrinsics(cfg: DemoConfig, layout: RunLayout) -> None:
    """Camera intrinsics from rendered views of the board, to ``camera/intrinsics.json``."""
    from arreg.app.calibration.intrinsics import calibrate_camera, rendered_views

    seed = cfg.seeds()["camera"]
    fixture = _fixture(cfg)
    command = _command_line("calibrate", "camera", "--simulate", "--frames", cfg.camera_views, "--seed", seed,
                            *_fixture_args(cfg), "-o", layout.intrinsics_json)
    result = calibrate_camera(rendered_views(fixture, cfg.camera_views, seed), fixture, seed=seed, command=command,
                              inputs={"fixture": cfg.fixture})
    result.save(layout.intrinsics_json)
    _note(f"intrinsics from {len(result.fit.per_view_rms_px)} of {result.frames_read} views: "
          f"RMS {result.fit.rms_px:.3f} px, focal length error {result.focal_error_pct()[0]:+.3f} %")


def step_head_camera(cfg: DemoConfig, layout: RunLayout) -> None:
    """Head-to-camera from simulated stations, tracker poses corrected by the best model built."""
    from arreg.app.calibration.head_camera import calibrate_head_camera, simulated_stations

    aware = layout.model(ORIENTATION_METHOD)
    model = aware if aware.is_file() else layout.model("lut")  # --quick builds no orientation-aware table
    seed = cfg.seeds()["camera"]
    argv = ["calibrate", "head-camera", "--simulate", "--lab", cfg.lab, "--camera", layout.intrinsics_json,
            "--correction", model, "--stations", cfg.stations, "--seed", seed, *_fixture_args(cfg),
            "-o", layout.head_camera_json]
    stations = simulated_stations(_fixture(cfg), cfg.lab, camera=layout.intrinsics_json, n_stations=cfg.stations,
                                  seed=seed, correction=model, log=_note)
    result = calibrate_head_camera(stations, with_leave_one_out=not cfg.quick, seed=seed,
                                   command=_command_line(*argv, *(["--no-loo"] if cfg.quick else [])),
                                   inputs={"camera": layout.intrinsics_json, "correction": model,
                                           "fixture": cfg.fixture})
    result.save(layout.head_camera_json)
    truth = result.main.truth_error
    _note(f"head-to-camera from {result.main.stations} stations: rotation error {truth['rotation_error_deg']:.3f} deg, "
          f"translation error {truth['translation_error_mm']:.2f} mm vs the simulator's truth")


def _pipeline_config(cfg: DemoConfig, layout: RunLayout, variants: list[str], n_frames: int, **kw):
    from arreg.app.pipeline.config import PipelineConfig

    models = {m: str(layout.model(m)) for m in ("lut", ORIENTATION_METHOD) if layout.model(m).is_file()}
    return PipelineConfig.simulated(lab=cfg.lab, camera=str(layout.intrinsics_json),
                                    cam2receiver=str(layout.head_camera_json), rig="head", models=models,
                                    variants=variants, n_frames=n_frames, size=cfg.size,
                                    seed=cfg.seeds()["pipeline"], fixture=cfg.fixture, **kw)


def step_throughput(cfg: DemoConfig, layout: RunLayout, own_processes=lambda: 1) -> dict:
    """``lut+vision`` alone (rendering and measurement, no recording): the throughput the report judges.

    The load average before and after goes to ``throughput/load.json``; a measurement on a busy
    machine (:func:`arreg.app.demo.load.busy`) that falls short of the target is made once more.
    ``own_processes()``: how many of the demo's processes run meanwhile (this one included)."""
    from arreg.app.demo.load import load_average, load_record
    from arreg.app.pipeline.run import run_pipeline
    from arreg.app.report.targets import REALTIME_RATIO_TARGET

    config = _pipeline_config(cfg, layout, ["lut+vision"], min(THROUGHPUT_FRAMES, cfg.frames), record=False)
    attempts = []
    for _ in range(2):
        before, own_before = load_average(), own_processes()
        result = run_pipeline(config, layout.throughput, show_progress=False)
        # the side process counts as ours if it ran for any of the measurement
        record = load_record(before, load_average(), max(own_before, own_processes()))
        attempts.append({**record, "fps": result["fps"], "realtime_ratio": result["realtime_ratio"]})
        if not record["busy"] or result["realtime_ratio"] >= REALTIME_RATIO_TARGET:
            break
        _note(f"throughput {result['realtime_ratio']:.2f}x real time on a busy machine (1-minute load "
              f"{record['load_1min']:.2f} on {record['cores']} cores): measuring once more")
    write_json(layout.throughput_load_json, {**attempts[-1], "attempts": attempts})
    return result


def step_pipeline(cfg: DemoConfig, layout: RunLayout, show_progress: bool = True) -> dict:
    """The see-through pipeline over the rig's head trajectory, every variant on the same frames."""
    from arreg.app.pipeline.run import run_pipeline

    # raw+vision is the paper's Figure 2a (FOB position, landmark orientation), lut+vision its 2b;
    # the orientation-aware table runs alone to show what it does without landmarks.
    aware = [ORIENTATION_METHOD, f"{ORIENTATION_METHOD}+vision"] if layout.model(ORIENTATION_METHOD).is_file() else []
    variants = ["raw", "raw+vision", "lut", "lut+vision", *aware, "truth"]
    return run_pipeline(_pipeline_config(cfg, layout, variants, cfg.frames), layout.pipeline, show_progress=show_progress)


def step_distortion_run(cfg: DemoConfig, layout: RunLayout) -> dict:
    """The distortion flag's run (``trust/distortion/``): the cart wheeled in, ``lut`` only.
    Needs nothing but the ``lut`` model, so the demo runs it in its pool beside later steps."""
    from arreg.app.demo.trust import distortion_run

    return distortion_run(layout, cfg.distortion_frames, cfg.seeds()["distortion"])


def step_trust(cfg: DemoConfig, layout: RunLayout, flag=None) -> None:
    """The ``lut`` model's bound on the held-out sets, the drift check, the safe volume
    (:mod:`arreg.app.demo.trust`); ``flag``: the pending :func:`step_distortion_run` (None: run it here)."""
    from arreg.app.demo import trust

    cov = trust.write_coverage(layout)["pooled"]
    _note(f"95 % bound on {cov['position']['readings']} held-out readings: coverage position "
          f"{100 * cov['position']['coverage']:.1f} %, orientation {100 * cov['orientation']['coverage']:.1f} %")
    drift = trust.write_drift(layout, cfg.drift_samples, cfg.seeds()["drift"])["checks"]
    _note("drift check: " + ", ".join(f"{lab} {c['verdict']} (expected {c['expected']})" for lab, c in drift.items()))
    volume = trust.write_volume(layout)
    _note("safe volume: " + "; ".join(f"< {1000 * r['threshold_m']:g} mm {r['litres']:.1f} l" for r in volume["regions"]))
    d = flag.result() if flag is not None else step_distortion_run(cfg, layout)
    t = d.get("truth") or {}
    _note(f"distortion flag: {d['frames_flagged']} of {d['frames_tested']} frames flagged; sensitivity "
          f"{t.get('sensitivity')}, specificity {t.get('specificity')}")
