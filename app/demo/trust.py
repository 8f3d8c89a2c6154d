"""The demo's ``trust`` step: how far the demo's ``lut`` model can be trusted, into ``trust/``.

* ``coverage.json``: its 95 % position and orientation bounds against the actual residuals on
  the held-out test sets (``arreg lut evaluate``'s numbers per set, pooled, and every reading's
  bound and residual for the report's plot);
* ``drift.json``: ``arreg lut check`` on a fresh session from the unchanged lab (expected
  ``valid``) and from the cart lab (expected ``recalibrate``), the sessions beside it;
* ``volume.nrrd``, ``volume.json``, ``volume_slice.png``: ``arreg lut volume`` and a slice;
* ``distortion/``: ``arreg run --sim`` in the lab where the cart is wheeled in, ``lut`` only,
  for the distortion flag's timeline (:func:`distortion_run`, which the demo runs in its
  process pool beside the other steps).

Each JSON holds the ``arreg`` command lines that make the same files (``provenance``).
"""
from __future__ import annotations

import numpy as np

from arreg.app.report.layout import TEST_SETS, RunLayout
from arreg.calib.errors import InputError
from arreg.calib.json_output import write_json

MODEL = "lut"
DRIFT_LABS = {"unc-lab": "valid", "unc-lab-cart": "recalibrate"}  # lab -> the verdict it should get
DISTORTION_LAB = "unc-lab-cart-arrives"
DISTORTION_SIZE = (320, 240)  # the flag's figures do not depend on the size (benchmarks/RESULTS.md)
VOLUME_SPACING_MM = 20.0


def _command_line(*argv) -> str:
    return " ".join(["arreg", *map(str, argv)])


def _pooled(bound_m, residual_m) -> dict:
    """Coverage, sharpness and Spearman of pooled bounds and residuals (as ``lut evaluate`` per set)."""
    from scipy.stats import spearmanr

    b, r = np.asarray(bound_m, float), np.asarray(residual_m, float)
    n = len(r)
    return {"readings": n, "coverage": float(np.mean(r <= b)) if n else None,
            "sharpness": float(np.median(b) / np.median(r)) if n and np.median(r) > 0 else None,
            "spearman": float(spearmanr(b, r)[0]) if n > 2 else None}


def write_coverage(layout: RunLayout) -> dict:
    """The bound against the residual on every held-out test set, to ``trust/coverage.json``."""
    from arreg.calib.correction import load_model
    from arreg.calib.correction.evaluate import evaluate
    from arreg.calib.metrics import orientation_error_deg, position_error_m
    from arreg.calib.readings_csv import read_readings
    from arreg.calib.samples import summarize_samples

    model_file = layout.model(MODEL)
    model = load_model(model_file)
    sets, points = {}, {"set": [], "distance_m": [], "pos_bound_mm": [], "pos_residual_mm": [], "ori_bound_deg": [],
                        "ori_residual_deg": []}
    for name in TEST_SETS:
        csv = layout.test_set(name)
        samples = summarize_samples(read_readings(csv), str(csv))
        sets[name] = evaluate(model, samples)
        # what evaluate scores the bound on: the quiet samples inside the model
        s = samples.subset(model.inside(samples.tracker_position_m) & samples.quiet_mask())
        p, q, pos95, ori95 = model.correct_with_bound(s.tracker_position_m, s.tracker_quat_wxyz)
        points["set"] += [name] * len(s)
        points["distance_m"] += np.linalg.norm(s.tracker_position_m, axis=1).tolist()
        points["pos_bound_mm"] += (1000 * pos95).tolist()
        points["pos_residual_mm"] += (1000 * position_error_m(p, s.truth_position_m)).tolist()
        points["ori_bound_deg"] += np.degrees(ori95).tolist()
        points["ori_residual_deg"] += orientation_error_deg(q, s.truth_quat_wxyz).tolist()
    pooled = {"position": _pooled(points["pos_bound_mm"], points["pos_residual_mm"]),
              "orientation": _pooled(points["ori_bound_deg"], points["ori_residual_deg"])}
    pooled["position"]["median_bound_mm"] = float(np.median(points["pos_bound_mm"]))
    pooled["orientation"]["median_bound_deg"] = float(np.median(points["ori_bound_deg"]))
    result = {"model": str(model_file.relative_to(layout.root)), "method": model.method, "sets": sets,
              "pooled": pooled, "readings": points,
              "provenance": {"commands": [_command_line("lut", "evaluate", model_file, layout.test_set(n), "--json")
                                          for n in TEST_SETS]}}
    write_json(layout.coverage_json, result)
    return result


def write_drift(layout: RunLayout, samples: int, seed: int) -> dict:
    """A fresh session of ``samples`` samples per lab of :data:`DRIFT_LABS` (the same seed: the
    same operator poses), each checked against the model, to ``trust/drift.json``."""
    from arreg.app.correction.check_file import check_csv
    from arreg.app.simulated_lab.session_csv import collect_session_csv

    model_file = layout.model(MODEL)
    checks, commands = {}, []
    for lab, expected in DRIFT_LABS.items():
        csv = layout.drift_session(lab)
        collect_session_csv(csv, samples, lab=lab, seed=seed)
        try:
            result = check_csv(model_file, csv).to_json()
        except InputError as exc:  # too few readings inside a small (--quick) table: say so, do not stop the demo
            result = {"verdict": None, "error": str(exc), "samples": samples}
        checks[lab] = {**result, "expected": expected, "readings": str(csv.relative_to(layout.root))}
        commands += [_command_line("sim", "collect", "--lab", lab, "--samples", samples, "--seed", seed, "-o", csv),
                     _command_line("lut", "check", model_file, csv, "--json")]
    result = {"model": str(model_file.relative_to(layout.root)), "samples": samples, "seed": seed, "checks": checks,
              "provenance": {"commands": commands}}
    write_json(layout.drift_json, result)
    return result


def write_volume(layout: RunLayout, spacing_mm: float = VOLUME_SPACING_MM) -> dict:
    """The model's safe volume (NRRD, its regions as JSON, an axial slice PNG with a colorbar)."""
    from arreg.app.correction.volume_file import write_volume_file
    from arreg.app.correction.volume_slice import render_slice

    model_file = layout.model(MODEL)
    written = write_volume_file(model_file, layout.volume_nrrd, spacing_mm)
    index = render_slice(written.volume, layout.volume_png, "axial")
    v = written.volume
    result = {**written.to_json(), "slice": {"plane": "axial", "index": index,
                                             "z_m": float(v.axes_m()[2][index])},
              "provenance": {"commands": [_command_line("lut", "volume", model_file, "-o", layout.volume_nrrd,
                                                        "--spacing-mm", f"{spacing_mm:g}", "--json")]}}
    write_json(layout.volume_json, result)
    return result


def distortion_run(layout: RunLayout, n_frames: int, seed: int) -> dict:
    """The see-through pipeline in :data:`DISTORTION_LAB` with the demo's ``lut`` model only, no
    recording, into ``trust/distortion/`` (``registration.json`` ``distortion_flag`` scores it)."""
    from arreg.app.pipeline.config import PipelineConfig
    from arreg.app.pipeline.run import run_pipeline

    model_file = layout.model(MODEL)
    config = PipelineConfig.simulated(DISTORTION_LAB, models={MODEL: str(model_file)}, n_frames=n_frames,
                                      size=DISTORTION_SIZE, variants=[MODEL], seed=seed, record=False)
    result = run_pipeline(config, layout.distortion, show_progress=False)
    width, height = DISTORTION_SIZE
    command = _command_line("run", "--sim", DISTORTION_LAB, "--model", f"{MODEL}={model_file}", "--variants", MODEL,
                            "--frames", n_frames, "--size", f"{width}x{height}", "--seed", seed, "--no-record",
                            "--out", layout.distortion)
    write_json(layout.distortion / "provenance.json", {"commands": [command], "seed": seed})
    return result["distortion_flag"]
