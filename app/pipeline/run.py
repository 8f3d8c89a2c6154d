"""The frame loop: tracker reading -> correction -> camera pose -> landmarks -> orientation
correction -> overlay render + composite -> misregistration, for every variant on the
same frames, with progress and per-stage timing.

Outputs in ``out_dir`` (see :func:`run_pipeline`): ``registration_frames.csv``,
``registration.json``, ``comparison.mkv`` (FFV1) / ``comparison.mp4`` and ``stills/*.png``.

Every frame carries its fault flags (frame gaps, tracker dropouts, readings outside the
table, no landmarks: :mod:`arreg.app.pipeline.faults`); frames without a pose are excluded from
the statistics and counted, never a crash.

Overlap (``PipelineConfig.overlap``, default off for latency; ``arreg run --overlap`` turns it on):
the tags and grid features of frame k+1 are found on one worker thread while the main
thread, which alone makes GL calls (moderngl contexts are not thread-safe), corrects,
renders, composites and measures frame k. Per-frame rows, statistics and fault flags are
bit-identical to the sequential path; only the timing differs.

Timing (milliseconds per frame, medians): ``detect`` (tracker interpolation, which may
predict the tag crop, + tags + grid features, wherever it ran), ``detect_wait`` (the main
thread blocked on the worker; 0 sequential), ``correct`` (table, hybrid/PnP for all
variants), ``render`` (GL draw of every variant's overlay), ``readback``, ``composite``,
``measure``; ``total`` is the main thread's time on the frame: the tracker reading, the
detection (sequential) or the wait for it (overlap), and the rest (the source's own
rendering of the simulated "video" and the video encoding are reported apart as ``source``
and ``record``: a camera delivers frames for free and recording is optional). ``fps`` =
1000 / mean total; ``latency_ms`` = median time from a frame's arrival to its composited
output for the first variant with vision (or the first variant). With overlap, frame k is
finished only after frame k+1 has arrived, so its latency includes taking frame k+1 from the
source (with a camera, waiting for it: up to a frame period); ``latency_ms_without_source``
leaves that out (the same as ``latency_ms`` sequential).
"""
from __future__ import annotations

import csv
import io
import math
import time
from collections import Counter, defaultdict
from concurrent.futures import ThreadPoolExecutor
from contextlib import closing
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from arreg.app.pipeline.config import PipelineConfig, config_summary
from arreg.app.pipeline.export import SourceExporter
from arreg.app.pipeline.faults import FaultMarker
from arreg.app.pipeline.hybrid import correction_landmarks, usable_detections
from arreg.app.pipeline.measure import FeatureFinder, Observed, measure
from arreg.app.pipeline.overlay import Overlay, composite_sparse
from arreg.app.pipeline.recording import ComparisonRecorder, label_tile
from arreg.app.pipeline.roi import RoiDetector
from arreg.app.pipeline.sim_models import quick_model
from arreg.app.pipeline.sources import open_source
from arreg.app.pipeline.tracker_stream import OK, estimate_latency
from arreg.app.pipeline.variants import Variants
from arreg.app.progress import progress
from arreg.app.render.context import create_context

from arreg.calib import rotations as rot
from arreg.calib.atomic_write import atomic_write
from arreg.calib.json_output import write_json
from arreg.calib.correction import load_model, method_names
from arreg.calib.errors import InputError
from arreg.calib.registration_error import ErrorStats
from arreg.calib.transforms import transform_from_pq
from arreg.tracking.landmarks.apriltags import TagDetector
from arreg.tracking.landmarks.board_pose import board_pose

CSV_FIELDS = ("frame", "t_s", "variant", "status", "n_landmarks_used", "n_features_measured", "px_mean",
              "px_median", "px_max", "mm_mean", "pos_err_mm", "ori_err_deg", "holloway_pos_px", "holloway_ori_px",
              "flags")
STAGES = ("detect", "detect_wait", "correct", "render", "readback", "composite", "measure", "total")
LATENCY_PREPASS_FRAMES = 150
REALTIME_FPS = 30.0


def _load_models(config: PipelineConfig, source) -> dict:
    models = {}
    for name, path in config.models.items():
        if path:
            models[name] = load_model(path)
        elif config.source == "sim":
            # No file: fit one on the simulated lab around where the head goes.
            p = source.tracker.position_m
            centre, half = (p.min(0) + p.max(0)) / 2, (p.max(0) - p.min(0)) / 2 + 0.12
            method = name if name in method_names() else "lut"
            models[name] = quick_model(source.lab, method, centre, half, source.tracker.quat_wxyz, seed=config.seed)
        else:
            raise InputError(None, f"model {name!r}", "no model file given (put NAME.npz in --calib or use --model)")
    return models


def _stats(values) -> dict:
    s = ErrorStats.of(values)
    return {"mean": s.mean, "median": s.median, "max": s.max, "count": s.count}


def make_detector(config: PipelineConfig, width: int) -> TagDetector:
    """pyapriltags with quad decimation 3 at 640 px wide (scaled with the width, at most 5), one
    thread: measured on the rig's frames, decimation 3 finds the same tags with the same corner
    RMS (0.026 px) as 2 in half the time (3.4 vs 6.9 ms); corners are refined at full resolution."""
    decimate = config.tag_decimate if config.tag_decimate else min(5.0, 3.0 * width / 640)
    return TagDetector(decimate=decimate, threads=config.tag_threads)


def _prepass_latency(config: PipelineConfig, source, detector: TagDetector) -> dict:
    """Estimate the tracker latency from the first frames' landmark poses (no rendering of overlays)."""
    t, quats = [], []
    for k, (frame, _) in enumerate(source.frames()):
        if k >= LATENCY_PREPASS_FRAMES:
            break
        dets = usable_detections(detector.detect(frame.image, source.camera), source.camera)
        bp = board_pose(dets, source.fixture, source.camera)
        t.append(frame.t_s)
        quats.append(rot.quat_from_matrix(bp.board2cam[:3, :3]) if bp is not None else np.full(4, np.nan))
    return estimate_latency(source.tracker, np.array(t), np.array(quats))


def _fmt(v: float, unit: str) -> str:
    return "-" if not np.isfinite(v) else f"{v:.1f} {unit}"


@dataclass
class Sensed:
    """What :meth:`FrameProcessor.sense` found in one frame: usable tag detections, the
    observed grid features and its own duration (s)."""

    detections: list
    observed: Observed
    detect_s: float


@dataclass
class FrameResult:
    """One frame through every variant: CSV rows, composited RGB images and per-feature
    errors by variant, stage times (s), frame-in to composited-out time (s) of the latency
    variant and, of that, time spent taking the next frame from the source (overlap only)."""

    rows: list[dict]
    images: dict[str, np.ndarray]
    errors: dict[str, tuple[np.ndarray, np.ndarray]]
    stage_s: dict[str, float]
    latency_s: float
    latency_source_s: float = 0.0


class FrameProcessor:
    """The per-frame work, with the objects it keeps between frames (detector, overlay renderer)."""

    def __init__(self, config: PipelineConfig, source, variants: Variants, detector: TagDetector, ctx):
        self.config, self.source, self.variants, self.detector = config, source, variants, detector
        self.finder = FeatureFinder(source.fixture, source.camera, config.holdout_tags)
        self.overlay = Overlay(ctx, source.camera, source.fixture, source.board2world, config.overlay_samples)
        self.faults = FaultMarker(getattr(source, "fps", config.fps))
        self.roi = RoiDetector(detector, source.camera, source.fixture, source.board2world) if config.tag_roi else None
        names = variants.names
        self.latency_variant = next((n for n in names if "+" in n or n == "vision"), names[0])

    def tracker_reading(self, t_s: float) -> tuple[np.ndarray, np.ndarray, str]:
        """Raw tracker position (3,) m, quaternion (4,) and status at frame time ``t_s``. Read on
        the main thread as the frame arrives: a live source replaces its stream between frames."""
        tracker = self.source.tracker
        if tracker is None:  # a live source before its second record
            return np.full(3, np.nan), np.full(4, np.nan), "no_tracker_data"
        pos, quat, status = tracker.poses_at(t_s)
        return pos[0], quat[0], status[0]

    def _detect(self, gray, position, quat, tracker_status):
        """Tags: in the crop the raw tracker pose predicts (:mod:`arreg.app.pipeline.roi`), else the whole frame."""
        if self.roi is None:
            return self.detector.detect(gray, self.source.camera)
        pred = transform_from_pq(position, quat) @ self.source.cam2receiver if tracker_status == OK else None
        return self.roi.detect(gray, pred)

    def sense(self, frame, reading) -> Sensed:
        """Tags and grid features of one frame. No GL and no state shared with :meth:`finish`
        (the detector and the crop counters are touched by one thread at a time), so it may run
        on the worker thread while the main thread finishes the previous frame."""
        t0 = time.perf_counter()
        gray = cv2.cvtColor(frame.image, cv2.COLOR_RGB2GRAY)
        dets = usable_detections(self._detect(gray, *reading), self.source.camera)
        observed = self.finder.observe(gray, dets)
        return Sensed(dets, observed, time.perf_counter() - t0)

    def process(self, frame, truth) -> FrameResult:
        """One frame, every stage on this thread (``overlap`` off)."""
        t_in = time.perf_counter()
        reading = self.tracker_reading(frame.t_s)
        sensed = self.sense(frame, reading)
        return self.finish(frame, truth, reading, sensed, t_in, time.perf_counter() - t_in - sensed.detect_s)

    def finish(self, frame, truth, reading, sensed: Sensed, t_in: float, read_s: float,
               wait_s: float | None = None) -> FrameResult:
        """Correction, render, composite and measurement of a sensed frame (the GL thread).

        ``t_in``: the frame's arrival (perf_counter, s); ``read_s``: the tracker reading's time;
        ``wait_s``: time this thread blocked on the worker's :meth:`sense`, None when it ran the
        sensing itself. ``total`` is this thread's time on the frame: the reading, the sensing or
        the wait for it, and the rest; ``detect`` the reading + the sensing wherever it ran."""
        src, cam = self.source, self.source.camera
        stage = dict.fromkeys(STAGES, 0.0)
        position, quat, tracker_status = reading
        dets, observed = sensed.detections, sensed.observed
        t1 = time.perf_counter()
        landmarks = correction_landmarks(dets, src.fixture, cam, self.config.holdout_tags)
        poses = self.variants.poses(position, quat, tracker_status, landmarks, truth)
        t2 = time.perf_counter()
        flags = ";".join(self.faults.flags(frame.t_s, tracker_status, len(landmarks),
                                           {p.status for p in poses.values()}))
        stage["detect"], stage["detect_wait"], stage["correct"] = read_s + sensed.detect_s, wait_s or 0.0, t2 - t1
        rows, images, errors, latency = [], {}, {}, float("nan")
        for name in self.variants.names:
            vp = poses[name]
            ta = td = time.perf_counter()
            out = frame.image
            if vp.cam2world is not None:
                self.overlay.draw(vp.cam2world)
                tb = time.perf_counter()
                rgba = self.overlay.read()
                tc = time.perf_counter()
                out = composite_sparse(frame.image, rgba)
                td = time.perf_counter()
                stage["render"] += tb - ta
                stage["readback"] += tc - tb
                stage["composite"] += td - tc
            if name == self.latency_variant:
                latency = td - t_in
            te = time.perf_counter()
            row, px, mm = measure(observed, vp.cam2world, cam, src.board2world, truth)
            stage["measure"] += time.perf_counter() - te
            rows.append({"frame": frame.index, "t_s": frame.t_s, "variant": name, "status": vp.status,
                         "n_landmarks_used": vp.n_landmarks_used, **row, "flags": flags})
            images[name], errors[name] = out, (px, mm)
        before = read_s + (sensed.detect_s if wait_s is None else wait_s)
        stage["total"] = before + time.perf_counter() - t1
        return FrameResult(rows, images, errors, stage, latency)

    def release(self) -> None:
        self.overlay.release()


def _tiles(result: FrameResult) -> dict[str, np.ndarray]:
    """Labelled images for the comparison video: variant, status, live error."""
    return {r["variant"]: label_tile(result.images[r["variant"]], r["variant"], [
        f"{r['status']}  landmarks {r['n_landmarks_used']}  features {r['n_features_measured']}",
        f"median {_fmt(r['px_median'], 'px')}  max {_fmt(r['px_max'], 'px')}  {_fmt(r['mm_mean'], 'mm')}"])
        for r in result.rows}


def _timed_frames(frames, source_s: list):
    """``frames`` with the time each took to arrive appended to ``source_s`` (s)."""
    it = iter(frames)
    while True:
        t0 = time.perf_counter()
        item = next(it, None)
        if item is None:
            return
        source_s.append(time.perf_counter() - t0)
        yield item


def _sequential(processor: FrameProcessor, frames, source_s: list):
    """(frame, FrameResult) in source order, every stage on this thread."""
    for frame, truth in _timed_frames(frames, source_s):
        yield frame, processor.process(frame, truth)


def _overlapped(processor: FrameProcessor, frames, source_s: list):
    """(frame, FrameResult) in source order, with frame k+1's :meth:`~FrameProcessor.sense` on one
    worker thread while this thread (the GL context's) finishes frame k. The AprilTag C detector
    (ctypes) and OpenCV release the GIL, so the two run on both cores.

    Frame k+1 is taken from the source only after frame k's sensing is done, so the worker never
    works while the source renders (the source's time is reported apart and excluded from
    ``total``). The worker does run during the caller's recording of frame k, which ``total``
    also excludes: with recording on, ``fps`` credits detection hidden behind the encoding."""
    it = _timed_frames(frames, source_s)
    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="arreg-sense") as pool:
        pending = None  # (frame, truth, arrival time, tracker reading, reading time, future sensing)
        while True:
            if pending is not None:
                t0 = time.perf_counter()
                sensed = pending[5].result()  # re-raises the worker's exception here
                wait_s = time.perf_counter() - t0
            item = next(it, None)
            arrived = None
            if item is not None:
                frame, truth = item
                t_in = time.perf_counter()
                reading = processor.tracker_reading(frame.t_s)
                read_s = time.perf_counter() - t_in
                arrived = (frame, truth, t_in, reading, read_s, pool.submit(processor.sense, frame, reading))
            if pending is not None:
                frame, truth, t_in, reading, read_s, _ = pending
                result = processor.finish(frame, truth, reading, sensed, t_in, read_s, wait_s)
                result.latency_source_s = source_s[-1] if arrived is not None else 0.0
                yield frame, result
            if arrived is None:
                return
            pending = arrived


def run_pipeline(config: PipelineConfig, out_dir: Path, show_progress: bool = True) -> dict:
    """Runs all configured variants over the same frames; writes into out_dir:
    registration_frames.csv  one row per (frame, variant): frame, t_s, variant, status (ok | no_landmarks |
                             dropout | outside_table | ...), n_landmarks_used, n_features_measured, px_mean,
                             px_median, px_max, mm_mean, pos_err_mm, ori_err_deg, holloway_pos_px, holloway_ori_px,
                             flags (the frame's fault kinds, ';'-joined, empty when clean: arreg.app.pipeline.faults)
    registration.json        {"variants": {name: {"pixels": {"mean","median","max"}, "mm": {"mean","median","max"},
                              "pose": {"position_mm": {...}, "orientation_deg": {...}}, "frames": {"ok": n,
                              "no_landmarks": n, ...}, "frames_measured": n}}, "faults": {...}
                              (:meth:`arreg.app.pipeline.faults.FaultMarker.summary`), "timing_ms": {"detect","correct",
                              "render","readback","measure","total"}, "fps", "realtime_ratio" (fps / 30),
                              "latency_ms", "config": {...}}
    comparison.mkv (FFV1), comparison.mp4, stills/*.png
    and returns the registration.json content as a dict."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    ctx = create_context()
    source = open_source(config, ctx)
    processor = recorder = exporter = None
    try:
        if "truth" in config.variants and config.source != "sim":
            raise InputError(None, "variants", "'truth' exists only in simulation")
        models = _load_models(config, source)
        try:
            variants = Variants(config.variants, models, source.cam2receiver, source.board2world,
                                source.camera, source.fixture)
        except ValueError as exc:
            raise InputError(None, "variants", str(exc)) from None
        detector = make_detector(config, source.camera.width)
        latency_info = None
        if config.tracker_latency_s is None:
            latency_info = _prepass_latency(config, source, detector)
            est = latency_info["latency_s"]
            source.tracker = source.tracker.with_latency(est if np.isfinite(est) else 0.0)
        processor = FrameProcessor(config, source, variants, detector, ctx)
        n = config.n_frames
        stills = set(config.stills) if config.stills else {0, n // 3, (2 * n) // 3}
        lossless = processor.latency_variant if config.lossless == "auto" else config.lossless
        if lossless not in ("grid", "none", *variants.names):
            raise InputError(None, "lossless", f"{lossless!r} is not a variant of this run, 'grid' or 'none'")
        recorder = ComparisonRecorder(out_dir, config.fps, stills, lossless) if config.record else None
        if config.save_source or config.source == "live":
            exporter = SourceExporter(out_dir / "source", source.camera.size, config.fps)

        rows: list[dict] = []
        acc = defaultdict(lambda: defaultdict(list))
        counts = defaultdict(Counter)
        timing = defaultdict(list)
        latencies, latencies_wo_source = [], []
        with progress(disable=not show_progress) as bar:
            task = bar.add_task("see-through pipeline", total=n, status="")
            stream = (_overlapped if config.overlap else _sequential)(processor, source.frames(), timing["source"])
            with closing(stream):  # an error below stops the worker here, before the source and GL go
                for frame, result in stream:
                    t_out = time.perf_counter()
                    for k, v in result.stage_s.items():
                        timing[k].append(v)
                    latencies.append(result.latency_s)
                    latencies_wo_source.append(result.latency_s - result.latency_source_s)
                    for r in result.rows:
                        name = r["variant"]
                        counts[name][r["status"]] += 1
                        a = acc[name]
                        a["px"].append(result.errors[name][0]), a["mm"].append(result.errors[name][1])
                        a["pos"].append(r["pos_err_mm"]), a["ori"].append(r["ori_err_deg"])
                        a["measured"].append(len(result.errors[name][0]) > 0)
                    rows += result.rows
                    if recorder is not None:
                        recorder.add(frame.index, _tiles(result), result.images)
                    if exporter is not None:
                        exporter.add(frame.image, frame.t_s)
                    bar.update(task, advance=1, status="  ".join(
                        f"{r['variant']} {_fmt(r['px_median'], 'px')}" for r in result.rows))
                    timing["record"].append(time.perf_counter() - t_out)
        if not rows:
            raise InputError(config.video, None, "no frames")
        files = recorder.close() if recorder is not None else {}
        recorder = None
        # a live source interpolates in a sliding window; its whole record is what was seen
        recorded = source.recorded_tracker() if hasattr(source, "recorded_tracker") else source.tracker
        if exporter is not None:
            exporter.close(recorded, source.t0_s, source.camera, source.cam2receiver, source.board2world, models,
                           port=config.port or config.source)
            exporter = None
            files["source"] = str(out_dir / "source")
        faults = processor.faults.summary(recorded, source.faults() if hasattr(source, "faults") else None)
        result = _summary(config, variants.names, acc, counts, timing, (latencies, latencies_wo_source), latency_info,
                          source, files)
        result["faults"] = faults
        if processor.roi is not None:
            result["tag_roi"] = {"crops": processor.roi.crops, "whole_frame": processor.roi.fallbacks}
        if config.record:
            result["recording"] = {"lossless": lossless, "lossless_file": files.get("comparison.mkv")}
        _write_csv(out_dir / "registration_frames.csv", rows)
        write_json(out_dir / "registration.json", result)
        return result
    finally:
        if recorder is not None:
            recorder.close(keep=False)
        if exporter is not None:
            exporter.video.close(keep=False)
        if processor is not None:
            processor.release()
        source.close()
        ctx.release()


def _median_ms(seconds: list[float]) -> float:
    return 1000 * float(np.nanmedian(seconds)) if np.isfinite(seconds).any() else float("nan")


def _summary(config, names, acc, counts, timing, latencies, latency_info, source, files) -> dict:
    variants = {}
    for name in names:
        a = acc[name]
        px = np.concatenate(a["px"]) if a["px"] else np.zeros(0)
        mm = np.concatenate(a["mm"]) if a["mm"] else np.zeros(0)
        variants[name] = {"pixels": _stats(px), "mm": _stats(mm),
                          "pose": {"position_mm": _stats(a["pos"]), "orientation_deg": _stats(a["ori"])},
                          "frames": dict(counts[name]), "frames_measured": int(np.sum(a["measured"]))}
    ms = {k: 1000 * float(np.median(v)) for k, v in timing.items()}
    mean_total = 1000 * float(np.mean(timing["total"]))
    fps = 1000.0 / mean_total if mean_total > 0 else math.inf
    return {"variants": variants,
            "timing_ms": {**ms, "total_mean": mean_total},
            "fps": fps, "realtime_ratio": fps / REALTIME_FPS,
            "latency_ms": _median_ms(latencies[0]),
            # overlap: frame k waits while frame k+1 is taken from the source (a camera: up to a frame period)
            "latency_ms_without_source": _median_ms(latencies[1]),
            "overlap": config.overlap,
            "tracker_latency": {"used_s": float(source.tracker.latency_s),
                                "estimate": latency_info,
                                "true_s": config.sim_latency_s if config.source == "sim" else None},
            "n_frames": len(timing["total"]), "size": list(config.size), "files": files,
            "config": config_summary(config)}


def _write_csv(path: Path, rows: list[dict]) -> None:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=CSV_FIELDS, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: (f"{v:.4f}" if isinstance(v, float) else v) for k, v in r.items()})
    with atomic_write(path) as f:
        f.write(buf.getvalue())
