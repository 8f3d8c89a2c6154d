"""See-through pipeline speed: throughput of ``lut+vision`` with rendering and
measurement at 640x480 (and 1280x720) as fps and ratio to a 30 fps source, where each
millisecond goes, and frame-in to composited-frame-out latency.

    python -m benchmarks.run pipeline

Baselines measured in the same run: a 30 fps camera (the real-time ratio), the full-frame
composite (``arreg.app.render.renderer.composite``) against the pipeline's sparse composite, the
overlay with 4x MSAA against none (the default), tag detection in the tracker-predicted crop
against the whole frame (``tag_roi``), and the overlay's draw + read-back with its ribbons
uploaded once (the renderer's cache) against re-uploaded every frame (the renderer before the
cache: a new :class:`Lines` object per draw misses it). ``lut+vision`` with the next frame's tag detection
overlapped on a worker thread (``overlap``) against one frame after another (the default),
alternated on the same frames in the same run (medians of repeats). The frame path against the
baseline revision's (:mod:`benchmarks.baseline`): ``lut+vision`` 640x480 sequential, each tree in
its own process, alternated on the same frames, with ``registration_frames.csv`` compared byte
for byte (target: >= 3.5x a 30 fps source, same results). The simulated camera's own rendering
of the "video" is the source, timed apart (a real camera delivers frames for free). The
machine's load average is printed: other processes on the 2 cores slow every figure.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from arreg.app.pipeline.config import PipelineConfig
from arreg.app.pipeline.overlay import composite_sparse
from arreg.app.pipeline.run import run_pipeline
from arreg.app.render.renderer import composite
from benchmarks.baseline import BASELINE_REV, baseline_env, baseline_tree
from benchmarks.timing import median_seconds

HERE = Path(__file__).resolve().parent
N_FRAMES = 90
STAGES = ("detect", "detect_wait", "correct", "render", "readback", "composite", "measure", "total")


def _run(tmp: Path, name: str, **kw) -> dict:
    config = PipelineConfig.simulated("unc-lab", record=False, **kw)
    r = run_pipeline(config, tmp / name, show_progress=False)
    return {"fps": r["fps"], "realtime_ratio": r["realtime_ratio"], "latency_ms": r["latency_ms"],
            "latency_ms_without_source": r["latency_ms_without_source"],
            "timing_ms": {k: r["timing_ms"][k] for k in STAGES + ("source",)},
            "median_px": {k: v["pixels"]["median"] for k, v in r["variants"].items()}}


def _overlay_upload_ms() -> tuple[float, float]:
    """Overlay draw + read-back (ms, medians) with the ribbons cached vs re-uploaded per draw."""
    from dataclasses import replace

    from arreg.app.pipeline.overlay import Overlay
    from arreg.app.pipeline.rig import Rig
    from arreg.app.render.context import create_context
    from arreg.tracking.camera.model import CameraModel
    from arreg.tracking.landmarks.layout import load_fixture

    rig, ctx = Rig.default(), create_context()
    overlay = Overlay(ctx, CameraModel.from_fov(640, 480, 60), load_fixture(), rig.board2world)
    _, cam2world = rig.camera_trajectory(1.0, rate_hz=10)
    pose, scene = cam2world[0], overlay.scene

    def fresh_lines():  # new Lines objects: the renderer's cache misses, as every draw did before it
        overlay.scene = replace(scene, lines=[replace(line) for line in scene.lines])
        overlay.render(pose)

    try:
        cached = median_seconds(lambda: overlay.render(pose), repeats=40)
        uploaded = median_seconds(fresh_lines, repeats=40)
    finally:
        overlay.release()
        ctx.release()
    return cached * 1e3, uploaded * 1e3


def _roi_detect_ms(n_frames: int = 30, repeats: int = 3) -> tuple[float, float]:
    """Tag detection (ms, medians over frames of the best of ``repeats``) on the whole frame vs in
    the crop the raw tracker predicts, alternated on the same simulated frames (a load change
    between two separate runs would otherwise decide the ratio)."""
    import time

    import cv2

    from arreg.app.pipeline.roi import RoiDetector
    from arreg.app.pipeline.frame import make_detector
    from arreg.app.pipeline.sources.simulated import SimSource
    from arreg.app.render.context import create_context
    from arreg.calib.transforms import transform_from_pq

    ctx = create_context()
    config = PipelineConfig.simulated("unc-lab", n_frames=n_frames)
    source = SimSource(config, ctx)
    detector = make_detector(config, 640)
    roi = RoiDetector(detector, source.camera, source.fixture, source.board2world)
    whole_ms, roi_ms = [], []
    try:
        for frame, _ in source.frames():
            gray = cv2.cvtColor(frame.image, cv2.COLOR_RGB2GRAY)
            p, q, _ = source.tracker_records().poses_at(frame.t_s)
            pred = transform_from_pq(p[0], q[0]) @ source.cam2receiver
            best = [np.inf, np.inf]
            for _ in range(repeats):
                for k, fn in enumerate((lambda: detector.detect(gray, source.camera), lambda: roi.detect(gray, pred))):
                    t0 = time.perf_counter()
                    fn()
                    best[k] = min(best[k], time.perf_counter() - t0)
            whole_ms.append(best[0] * 1e3), roi_ms.append(best[1] * 1e3)
    finally:
        source.close()
        ctx.release()
    return float(np.median(whole_ms)), float(np.median(roi_ms))


def _alternated(modes: tuple[str, str], run, repeats: int) -> tuple[dict[str, list[dict]], list[float]]:
    """``run(mode, k)`` for both modes ``repeats`` times, alternating which goes first (a load change
    between two separate series would otherwise decide the ratio); the runs by mode, and the
    1-minute load averages seen."""
    load = [os.getloadavg()[0]]
    runs: dict[str, list[dict]] = {m: [] for m in modes}
    for k in range(repeats):
        for mode in modes if k % 2 == 0 else modes[::-1]:
            runs[mode].append(run(mode, k))
            load.append(os.getloadavg()[0])
    return runs, load


def _medians(runs: dict[str, list[dict]], keys: tuple[str, ...]) -> dict:
    """Per mode: the median of each of ``keys`` and of each stage's time over the runs, and every fps."""
    return {mode: {**{key: float(np.median([r[key] for r in rs])) for key in keys},
                   "timing_ms": {s: float(np.median([r["timing_ms"][s] for r in rs])) for s in STAGES},
                   "fps_repeats": [r["fps"] for r in rs]}
            for mode, rs in runs.items()}


def _overlap_vs_sequential(tmp: Path, lut: dict, repeats: int = 3, n_frames: int = 60) -> dict:
    """``lut+vision`` 640x480 with the next frame's detection overlapped vs one frame after another,
    alternated ``repeats`` times on the same simulated frames; medians over the repeats."""
    runs, load = _alternated(("overlap", "sequential"), lambda mode, k: _run(
        tmp, f"{mode}{k}", models=lut, n_frames=n_frames, variants=["lut+vision"], overlap=mode == "overlap"), repeats)
    out = _medians(runs, ("fps", "realtime_ratio", "latency_ms", "latency_ms_without_source"))
    if runs["overlap"][0]["median_px"] != runs["sequential"][0]["median_px"]:
        raise AssertionError("overlap changed the registration errors")
    out.update(speedup=out["overlap"]["fps"] / out["sequential"]["fps"], repeats=repeats, n_frames=n_frames,
               load_average_1min=[min(load), max(load)])
    return out


def _print_overlap(o: dict) -> None:
    lo, hi = o["load_average_1min"]
    print(f"\nlut+vision 640x480, overlap vs sequential alternated on the same {o['n_frames']} frames, medians of "
          f"{o['repeats']} repeats, load average {lo:.1f}-{hi:.1f} on {os.cpu_count()} cpus:")
    for mode in ("overlap", "sequential"):
        r = o[mode]
        t = r["timing_ms"]
        print(f"  {mode:10s} {r['fps']:6.1f} fps = {r['realtime_ratio']:.2f}x 30 fps  (repeats "
              + ", ".join(f"{f:.1f}" for f in r["fps_repeats"])
              + f"); latency {r['latency_ms']:.1f} ms frame-in to composited-out, "
              f"{r['latency_ms_without_source']:.1f} ms without the next frame's source time; "
              f"detect {t['detect']:.2f} wait {t['detect_wait']:.2f} total {t['total']:.2f} ms")
    best = o["overlap"]["realtime_ratio"]
    print(f"  overlap / sequential {o['speedup']:.2f}x; target >= 2x real time on 2 cores: overlap "
          f"{best:.2f}x {'MET' if best >= 2 else 'NOT MET'} (sequential {o['sequential']['realtime_ratio']:.2f}x) "
          f"at load {lo:.1f}-{hi:.1f}")


def _child(which: str, tree: Path, model: str, out: Path, n_frames: int) -> dict:
    """One ``frame_path_child.py`` run in ``tree`` (``current`` or ``baseline``): its figures."""
    env = dict(baseline_env(tree) if which == "baseline" else os.environ, OPENBLAS_NUM_THREADS="1")
    cmd = [sys.executable, str(HERE / "frame_path_child.py"), which, model, str(out), str(n_frames)]
    done = subprocess.run(cmd, cwd=str(tree), env=env, capture_output=True, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def before_after(tmp: Path, model: str, rev: str = BASELINE_REV, repeats: int = 5, n_frames: int = 90) -> dict:
    """``lut+vision`` 640x480 sequential, this tree against the baseline revision ``rev``, each in
    its own process, alternated ``repeats`` times on the same simulated frames (medians of the
    repeats); the two ``registration_frames.csv`` must be byte-identical."""
    trees = {"current": HERE.parent, "baseline": baseline_tree(rev)}
    for which, tree in trees.items():  # warm-up: numba compiles each tree's kernels once
        _child(which, tree, model, tmp / f"warm-{which}", 4)
    runs, load = _alternated(("baseline", "current"), lambda which, k: _child(
        which, trees[which], model, tmp / f"{which}{k}", n_frames), repeats)
    csv = {w: (tmp / f"{w}0" / "registration_frames.csv").read_bytes() for w in runs}
    out = _medians(runs, ("fps", "realtime_ratio"))
    out.update(baseline_rev=rev, repeats=repeats, n_frames=n_frames, speedup=out["current"]["fps"] / out["baseline"]["fps"],
               registration_frames_identical=csv["baseline"] == csv["current"],
               load_average_1min=[min(load), max(load)])
    return out


def _print_before_after(o: dict) -> None:
    lo, hi = o["load_average_1min"]
    print(f"\nlut+vision 640x480 sequential, this tree vs {o['baseline_rev']} alternated on the same {o['n_frames']} "
          f"frames, medians of {o['repeats']} runs, load average {lo:.1f}-{hi:.1f} on {os.cpu_count()} cpus:")
    for which in ("baseline", "current"):
        r = o[which]
        t = r["timing_ms"]
        print(f"  {which:9s} {r['fps']:6.1f} fps = {r['realtime_ratio']:.2f}x 30 fps (runs "
              + ", ".join(f"{f:.1f}" for f in r["fps_repeats"]) + ") "
              + " ".join(f"{s} {t[s]:.2f}" for s in STAGES))
    ratio = o["current"]["realtime_ratio"]
    print(f"  current / baseline {o['speedup']:.2f}x; registration_frames.csv identical: "
          f"{o['registration_frames_identical']}; target >= 3.5x real time: {ratio:.2f}x "
          f"{'MET' if ratio >= 3.5 else 'NOT MET'}")


def main() -> dict:
    out: dict = {"load_average_1min": os.getloadavg()[0]}
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        # One quick model for every configuration (fitting is not part of the frame loop).
        first = run_pipeline(PipelineConfig.simulated("unc-lab", n_frames=2, variants=["lut"], record=False,
                                                      save_source=True), tmp / "model", show_progress=False)
        lut = {"lut": str(tmp / "model" / "source" / "calib" / "lut.npz")}
        del first
        runs = {
            "lut+vision 640x480": _run(tmp, "a", models=lut, n_frames=N_FRAMES, variants=["lut+vision"]),
            "lut+vision 640x480 4x MSAA": _run(tmp, "b", models=lut, n_frames=N_FRAMES, variants=["lut+vision"],
                                               overlay_samples=4),
            "lut+vision 1280x720": _run(tmp, "c", models=lut, n_frames=N_FRAMES // 2, variants=["lut+vision"],
                                        size=(1280, 720)),
            "raw,lut,lut+vision,truth 640x480": _run(tmp, "d", models=lut, n_frames=N_FRAMES // 2,
                                                     variants=["raw", "lut", "lut+vision", "truth"]),
        }
        overlap = _overlap_vs_sequential(tmp, lut)
        frame_path = before_after(tmp, lut["lut"])
        cached, uploaded = _overlay_upload_ms()
        whole, roi = _roi_detect_ms()
    rng = np.random.default_rng(0)
    frame = rng.integers(0, 256, (480, 640, 3), dtype=np.uint8)
    over = np.zeros((480, 640, 4), np.uint8)
    over[::16] = 255  # ~6 % coverage, like the grid overlay
    full = median_seconds(lambda: composite(frame, over), repeats=20)
    sparse = median_seconds(lambda: composite_sparse(frame, over), repeats=20)
    out.update(runs=runs, overlap=overlap, frame_path=frame_path, composite_full_ms=full * 1e3, composite_sparse_ms=sparse * 1e3,
               composite_speedup=full / sparse,
               tag_whole_frame_ms=whole, tag_roi_ms=roi, tag_roi_detect_ratio=whole / roi,
               overlay_cached_ms=cached, overlay_uploaded_ms=uploaded, overlay_cache_speedup=uploaded / cached,
               msaa_cost_ratio=runs["lut+vision 640x480 4x MSAA"]["timing_ms"]["render"]
               / runs["lut+vision 640x480"]["timing_ms"]["render"])
    print(f"load average (1 min) {out['load_average_1min']:.1f} on {os.cpu_count()} cpus")
    print(f"{'configuration (sequential)':34s} {'fps':>6s} {'x30fps':>6s} {'lat ms':>6s} {'-src':>6s} "
          + " ".join(f"{s:>8s}" for s in STAGES))
    for name, r in runs.items():
        t = r["timing_ms"]
        print(f"{name:34s} {r['fps']:6.1f} {r['realtime_ratio']:6.2f} {r['latency_ms']:6.1f} "
              f"{r['latency_ms_without_source']:6.1f} " + " ".join(f"{t[s]:8.2f}" for s in STAGES))
    print(f"composite full frame {full * 1e3:.2f} ms vs sparse {sparse * 1e3:.2f} ms: {full / sparse:.1f}x; "
          f"overlay 4x MSAA costs {out['msaa_cost_ratio']:.1f}x the render of none")
    print(f"tag detection {whole:.2f} ms whole frame vs {roi:.2f} ms in the tracker-predicted crop "
          f"(interleaved on the same frames): {whole / roi:.2f}x; overlay draw+read "
          f"{cached:.2f} ms with ribbons cached vs {uploaded:.2f} ms re-uploaded: {uploaded / cached:.2f}x")
    _print_overlap(overlap)
    _print_before_after(frame_path)
    return out


if __name__ == "__main__":
    main()
