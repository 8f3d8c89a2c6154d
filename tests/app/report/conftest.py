"""A small run directory made once per session: real simulated samples, real models,
and a fake pipeline output with the contract's files and columns."""
from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from arreg.calib.correction import build_model, save_model
from arreg.calib.readings_csv import write_readings
from arreg.calib.samples import summarize_samples
from arreg.app.studies import orientation_dependence as st
from arreg.app.report.layout import OUTDOORS, TEST_SETS, RunLayout
from arreg.app.report.orientation import write_study
from arreg.app.pipeline.frames_csv import COLUMNS, OPTIONAL, REQUIRED
from arreg.tracking.resources import lab_path
from arreg.tracking.sim.lab import Lab
from arreg.tracking.sim.operator import collect_readings

VARIANTS = {"raw": 20.0, "lut": 8.0, "lut+vision": 1.0, "truth": 0.2}  # median px of the fake run


def _write_frames(path, rng, n_frames: int = 30) -> dict[str, np.ndarray]:
    medians = {}
    lines = [",".join(REQUIRED + OPTIONAL)]  # a run from before the distortion columns
    for name, level in VARIANTS.items():
        med = level * rng.lognormal(0.0, 0.3, n_frames)
        medians[name] = med
        for k in range(n_frames):
            status = "no_landmarks" if (name == "lut+vision" and k == 3) else "ok"
            lines.append(f"{k},{k / 30:.4f},{name},{status},8,40,{1.1 * med[k]:.4f},{med[k]:.4f},{3 * med[k]:.4f},"
                         f"{0.9 * med[k]:.4f},{med[k]:.4f},0.1,{0.5 * med[k]:.4f},{0.5 * med[k]:.4f},"
                         + ("no_landmarks" if k == 3 else ""))
    lines.append("30,1.0,lut,dropout,0,0,,,,,,,,,dropout")  # a tracker dropout: empty numbers
    path.write_text("\n".join(lines) + "\n")
    return medians


def write_fake_pipeline(layout: RunLayout, seed: int = 0) -> dict:
    """registration.json, registration_frames.csv and one still as the pipeline writes them."""
    rng = np.random.default_rng(seed)
    layout.stills.mkdir(parents=True, exist_ok=True)
    medians = _write_frames(layout.registration_frames_csv, rng)
    summary = {"variants": {name: {"pixels": {"mean": float(1.1 * m.mean()), "median": float(np.median(m)),
                                              "max": float(3 * m.max())},
                                   "mm": {"mean": float(m.mean()), "median": float(np.median(m)), "max": float(m.max())},
                                   "pose": {"position_mm": {"mean": 1.0}, "orientation_deg": {"mean": 0.1}},
                                   "frames": {"ok": 30}} for name, m in medians.items()},
               "timing_ms": {"detect": 5.0, "total": 20.0}, "fps": 50.0, "realtime_ratio": 50 / 30,
               "latency_ms": 21.0, "config": {"n_frames": 30},
               "faults": {"frames_in": 31, "frames_clean": 29, "frames_dropped": 0,
                          "frames_flagged": {"frame_gap": 0, "dropout": 1, "no_tracker_data": 0,
                                             "outside_table": 0, "no_landmarks": 1},
                          "tracker": {"records": 120, "duplicate_timestamps": 2, "gaps": 1, "longest_gap_s": 0.25},
                          "video": None}}
    layout.registration_json.write_text(json.dumps(summary))
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    plt.imsave(layout.stills / "frame_0000.png", rng.uniform(size=(24, 32, 3)))
    return summary


@pytest.fixture(scope="session")
def calibration_run(tmp_path_factory):
    """collection/samples.csv, correction/{lut,polynomial}.npz, evaluation/*.csv (no pipeline)."""
    layout = RunLayout.at(tmp_path_factory.mktemp("run"))
    lab = Lab.from_toml(lab_path("unc-lab"))
    train = collect_readings(lab, 700, seed=5)
    write_readings(layout.samples_csv, train, ["lab: unc-lab", "seed: 5"])
    samples = summarize_samples(train)
    save_model(build_model("lut", samples, resolution=0.1, sigma=0.1, cutoff=0.3), layout.model("lut"))
    save_model(build_model("polynomial", samples, degree=2), layout.model("polynomial"))
    for k, name in enumerate(TEST_SETS):
        write_readings(layout.test_set(name), collect_readings(lab, 60, seed=100 + k))
    outdoors = Lab.from_toml(lab_path("outdoors"))
    write_readings(layout.test_set(OUTDOORS), collect_readings(outdoors, 60, seed=200))
    return layout


@pytest.fixture
def fake_pipeline():
    """``fake_pipeline(layout)`` writes a pipeline output into a run; returns its summary."""
    return write_fake_pipeline


@pytest.fixture
def run_copy(calibration_run, tmp_path) -> RunLayout:
    """A private copy of the calibration run (tests may add or break files)."""
    dst = tmp_path / "run"
    shutil.copytree(calibration_run.root, dst)
    return RunLayout.at(dst)


STUDY_ANGLES = st.orientation_grid(60.0, 30.0)  # 6 x 5 x 3 = 90 orientations: coarse, still a Figure 11 map
STUDY_SEED = 4


@pytest.fixture(scope="session")
def studies():
    """The unc-lab's §4.7 sweeps at three positions: ``(lab, [PositionStudy, ...])``."""
    lab = Lab.from_toml(lab_path("unc-lab"))
    return lab, st.fixed_position_study(lab, st.study_positions(lab, 2)[:3], STUDY_ANGLES, seed=STUDY_SEED)


@pytest.fixture
def add_study(studies):
    """``add_study(layout)`` writes the sweeps as the demo's orientation step does."""
    def write(layout: RunLayout) -> None:
        lab, sweeps = studies
        write_study(layout.orientation_study_json, lab, sweeps, STUDY_SEED, {"per_axis": 2, "az_step_deg": 60.0})
    return write


TRUST_PARTS = ("trust_coverage", "trust_drift", "trust_volume", "trust_distortion")
TRUST_VOLUME_SPACING_MM = 50.0  # coarse: the test is about the report, not the map


def write_fake_flag_run(layout: RunLayout, n_frames: int = 40) -> dict:
    """The distortion flag's run as the pipeline writes it (``trust/distortion/``): the true error
    ramps from 1 to 12 mm, the flag fires where the disagreement exceeds a 6 mm threshold."""
    from arreg.app.pipeline.distortion_score import score
    from arreg.app.pipeline.frames_csv import write_frames

    rng = np.random.default_rng(3)
    true_mm = np.linspace(1.0, 12.0, n_frames)
    disagreement_mm = true_mm + rng.normal(0.0, 0.3, n_frames)
    threshold_mm = np.full(n_frames, 6.0)
    flagged = disagreement_mm > threshold_mm
    numbers = {c: 1.0 for c in COLUMNS if c not in ("variant", "status", "flags")}
    rows = [{**numbers, "frame": k, "t_s": 10.0 + k / 30, "variant": "lut", "status": "ok",
             "flags": "distortion" if flagged[k] else "", "distortion_disagreement_mm": float(disagreement_mm[k]),
             "distortion_threshold_mm": float(threshold_mm[k]), "distortion_true_error_mm": float(true_mm[k])}
            for k in range(n_frames)]
    layout.distortion.mkdir(parents=True, exist_ok=True)
    write_frames(layout.distortion_frames_csv, rows)
    flag = {"model": "lut", "bound": True, "rule": "disagreement > tracker bound95 + landmark95",
            "frames_tested": n_frames, "frames_untested": 0, "frames_flagged": int(flagged.sum()),
            "truth": score(true_mm / 1000, flagged)}
    summary = {"variants": {"lut": {}}, "n_frames": n_frames, "size": [320, 240],
               "config": {"lab": "unc-lab-cart-arrives"}, "distortion_flag": flag}
    layout.distortion_json.write_text(json.dumps(summary))
    (layout.distortion / "provenance.json").write_text(json.dumps({"commands": ["arreg run --sim unc-lab-cart-arrives"]}))
    return summary


@pytest.fixture(scope="session")
def trust_files(calibration_run, tmp_path_factory):
    """The demo's trust step on the small calibration run (real coverage, drift check and
    volume; a fake flag run): the ``trust/`` folder."""
    from arreg.app.demo import trust

    layout = RunLayout.at(tmp_path_factory.mktemp("trust") / "run")
    shutil.copytree(calibration_run.root, layout.root)
    trust.write_coverage(layout)
    trust.write_drift(layout, 20, seed=11)
    trust.write_volume(layout, TRUST_VOLUME_SPACING_MM)
    write_fake_flag_run(layout)
    return layout.trust


@pytest.fixture
def add_trust(trust_files):
    """``add_trust(layout)`` puts the trust step's files into a run."""
    def write(layout: RunLayout) -> None:
        shutil.copytree(trust_files, layout.trust)
    return write
