"""The pipeline end to end on a short simulated run (shared fixture), its files and its replay."""
import csv
import json

import cv2
import numpy as np
import pytest

from arreg.app.pipeline.recording import label_band_px
from arreg.app.pipeline.frames_csv import COLUMNS
from tests.app.conftest import ALL_VARIANTS, DROPOUT, N_FRAMES


def _rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_contract_files_and_keys(sim_run):
    _, out, result = sim_run
    for name in ("registration_frames.csv", "registration.json", "comparison.mkv", "comparison.mp4",
                 "stills/frame00003_grid.png", "stills/frame00003_lut_vision.png"):
        assert (out / name).is_file(), name
    assert json.loads((out / "registration.json").read_text()) == json.loads(json.dumps(result))
    assert set(result) >= {"variants", "timing_ms", "fps", "realtime_ratio", "latency_ms", "config"}
    assert set(result["timing_ms"]) >= {"detect", "correct", "render", "readback", "measure", "total"}
    assert result["realtime_ratio"] == pytest.approx(result["fps"] / 30)
    for name in ALL_VARIANTS:
        v = result["variants"][name]
        assert set(v) == {"pixels", "mm", "pose", "frames", "frames_measured"}
        assert {"mean", "median", "max"} <= set(v["pixels"]) and {"mean", "median", "max"} <= set(v["mm"])
        assert set(v["pose"]) == {"position_mm", "orientation_deg"}
        assert sum(v["frames"].values()) == N_FRAMES
    with open(out / "registration_frames.csv", newline="") as f:
        assert tuple(next(csv.reader(f))) == COLUMNS
    assert len(_rows(out / "registration_frames.csv")) == N_FRAMES * len(ALL_VARIANTS)


def test_registration_improves_in_the_papers_order(sim_run):
    v = sim_run[2]["variants"]
    med = {k: v[k]["pixels"]["median"] for k in v}
    assert med["lut+vision"] <= 2.0
    assert med["raw"] >= 10 * med["lut+vision"]
    assert med["lut+vision"] < med["lut"] < med["raw"]
    assert med["truth"] < 0.3  # the measurement's own floor
    assert v["lut"]["pose"]["orientation_deg"]["median"] < v["raw"]["pose"]["orientation_deg"]["median"]


def test_dropout_frames_are_marked_and_carry_no_numbers(sim_run):
    config, out, result = sim_run
    rows = _rows(out / "registration_frames.csv")
    t0 = min(float(r["t_s"]) for r in rows)
    for r in rows:
        in_gap = DROPOUT[0] + 0.1 < float(r["t_s"]) - t0 < DROPOUT[0] + DROPOUT[1] - 0.1 + 1e-9
        if r["variant"] in ("raw", "lut", "lut+vision", "lut+pnp") and in_gap:
            assert r["status"] == "dropout" and r["px_median"] == "nan" and r["pos_err_mm"] == "nan", r
        if r["variant"] in ("vision", "truth"):
            assert r["status"] == "ok"
    assert result["variants"]["lut+vision"]["frames"]["dropout"] >= 3


def test_lossless_video_and_stills_agree_bit_for_bit(sim_run):
    _, out, _ = sim_run
    cap = cv2.VideoCapture(str(out / "comparison.mkv"))
    frames = []
    while True:
        ok, bgr = cap.read()
        if not ok:
            break
        frames.append(bgr)
    assert len(frames) == N_FRAMES and frames[3].shape == (480, 640, 3)
    assert sim_run[2]["recording"]["lossless"] == "lut+vision"  # the hybrid's composited frames, unlabelled
    # the labelled still differs only in its label band; below it, the same pixels
    band = label_band_px(640, 2)
    still = cv2.imread(str(out / "stills/frame00003_lut_vision.png"))
    np.testing.assert_array_equal(frames[3][band:], still[band:])
    assert np.abs(frames[3][:band].astype(int) - still[:band]).max() > 50  # the band is not in the lossless file
    mp4 = cv2.VideoCapture(str(out / "comparison.mp4"))
    assert mp4.isOpened() and int(mp4.get(cv2.CAP_PROP_FRAME_COUNT)) == N_FRAMES


@pytest.mark.slow
def test_lossless_choice_grid_none_and_a_bad_name(sim_run, tmp_path, ctx):
    from arreg.app.pipeline.config import PipelineConfig
    from arreg.app.pipeline.run import run_pipeline
    from arreg.calib.errors import InputError

    lut = {"lut": str(sim_run[1] / "source" / "calib" / "lut.npz")}
    cfg = PipelineConfig.simulated("unc-lab", models=lut, n_frames=2, variants=["raw", "lut"], stills=[])
    r = run_pipeline(cfg.with_(lossless="grid"), tmp_path / "grid", show_progress=False, ctx=ctx)
    cap = cv2.VideoCapture(str(tmp_path / "grid" / "comparison.mkv"))
    assert r["recording"]["lossless"] == "grid" and cap.read()[1].shape == (480, 1280, 3)  # two tiles side by side
    r = run_pipeline(cfg.with_(lossless="none"), tmp_path / "none", show_progress=False, ctx=ctx)
    assert r["recording"]["lossless_file"] is None and not (tmp_path / "none" / "comparison.mkv").exists()
    assert (tmp_path / "none" / "comparison.mp4").is_file()
    with pytest.raises(InputError, match="'lut\\+vision' is not a variant of this run"):
        run_pipeline(cfg.with_(lossless="lut+vision"), tmp_path / "bad", show_progress=False, ctx=ctx)
