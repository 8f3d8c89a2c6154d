"""A see-through pipeline run: every configured variant over the same frames of one source.

Per frame (:mod:`arreg.app.pipeline.frame`): tracker reading -> correction -> camera pose ->
landmarks -> orientation correction -> overlay render + composite -> misregistration, with
progress and per-stage timing; frames come one after another or overlapped
(:mod:`arreg.app.pipeline.schedule`); what was measured is summarised in
``registration.json`` (:mod:`arreg.app.pipeline.summary`) and ``registration_frames.csv``
(:mod:`arreg.app.pipeline.frames_csv`).

Every frame carries its fault flags (frame gaps, tracker dropouts, readings outside the
table, no landmarks, a dynamic distortion: :mod:`arreg.app.pipeline.faults`); frames without a
pose are excluded from the statistics and counted, never a crash.
"""
from __future__ import annotations

import time
from contextlib import closing
from pathlib import Path

import numpy as np

from arreg.app.pipeline.config import PipelineConfig, config_summary
from arreg.app.pipeline.export import SourceExporter
from arreg.app.pipeline.frame import FrameProcessor, make_detector
from arreg.app.pipeline.frames_csv import write_frames
from arreg.app.pipeline.latency import estimate_from_source
from arreg.app.pipeline.models import load_models
from arreg.app.pipeline.recording import ComparisonRecorder, format_error, labelled_tiles
from arreg.app.pipeline.schedule import overlapped, sequential
from arreg.app.pipeline.sources import open_source
from arreg.app.pipeline.summary import RunSummary
from arreg.app.pipeline.variants import Variants
from arreg.app.progress import progress
from arreg.app.render.context import create_context
from arreg.calib.errors import InputError
from arreg.calib.json_output import write_json


def run_pipeline(config: PipelineConfig, out_dir: Path, show_progress: bool = True, ctx=None) -> dict:
    """Run ``config`` and write into ``out_dir``: ``registration_frames.csv``
    (:mod:`~arreg.app.pipeline.frames_csv`), ``registration.json``
    (:mod:`~arreg.app.pipeline.summary`), with recording on ``comparison.mkv`` (FFV1) /
    ``comparison.mp4`` and ``stills/*.png`` (:mod:`~arreg.app.pipeline.recording`), with
    ``save_source`` (always for live devices) ``source/`` (:mod:`~arreg.app.pipeline.export`).
    Returns the ``registration.json`` content.

    ``ctx``: the GL context to render with (made and released here when None); it must belong
    to this thread.
    """
    names = config.variant_names()
    if "truth" in names and config.source != "sim":
        raise InputError(None, "variants", "'truth' exists only in simulation")
    out_dir = Path(out_dir)
    own_ctx = ctx is None
    ctx = create_context() if own_ctx else ctx
    source = processor = recorder = exporter = None
    try:
        source = open_source(config, ctx)
        models = load_models(config, source)
        try:
            variants = Variants(names, models, source.cam2receiver, source.board2world,
                                source.camera, source.fixture)
        except ValueError as exc:
            raise InputError(None, "variants", str(exc)) from None
        detector = make_detector(config, source.camera.width)
        latency_s, latency_info = config.tracker_latency_s, None
        if latency_s is None:
            latency_info = estimate_from_source(source, detector)
            latency_s = latency_info["latency_s"] if np.isfinite(latency_info["latency_s"]) else 0.0
        processor = FrameProcessor(config, source, variants, detector, ctx, latency_s)
        lossless = processor.latency_variant if config.lossless == "auto" else config.lossless
        if lossless not in ("grid", "none", *variants.names):
            raise InputError(None, "lossless", f"{lossless!r} is not a variant of this run, 'grid' or 'none'")
        out_dir.mkdir(parents=True, exist_ok=True)
        n = config.n_frames
        if config.record:
            stills = set(config.stills) if config.stills else {0, n // 3, (2 * n) // 3}
            recorder = ComparisonRecorder(out_dir, config.fps, stills, lossless)
        if config.save_source or config.source == "live":
            exporter = SourceExporter(out_dir / "source", source.camera.size, config.fps)

        rows: list[dict] = []
        summary = RunSummary(variants.names)
        with progress(disable=not show_progress) as bar:
            task = bar.add_task("see-through pipeline", total=n, status="", unit="frames")
            schedule = overlapped if config.overlap else sequential
            stream = schedule(processor, source.frames(), summary.timing["source"])
            with closing(stream):  # an error below stops the worker here, before the source and GL go
                for item, result in stream:
                    t_out = time.perf_counter()
                    summary.add(result)
                    rows += result.rows
                    if recorder is not None:
                        recorder.add(item.frame.index, labelled_tiles(result.rows, result.images), result.images)
                    if exporter is not None:
                        exporter.add(item.frame.image, item.frame.t_s)
                    bar.update(task, advance=1, status="  ".join(
                        f"{r['variant']} {format_error(r['px_median'], 'px')}" for r in result.rows))
                    summary.timing["record"].append(time.perf_counter() - t_out)
        if not rows:
            raise InputError(config.video, None, "no frames")
        files = recorder.close() if recorder is not None else {}
        recorder = None
        records = source.tracker_records()
        if exporter is not None:
            exporter.close(records, source.t0_s, source.camera, source.cam2receiver, source.board2world, models,
                           port=config.port or config.source, fixture=source.fixture)
            exporter = None
            files["source"] = str(out_dir / "source")
        result = {"variants": summary.variants(), **summary.speed(), "overlap": config.overlap,
                  "tracker_latency": {"used_s": float(latency_s), "estimate": latency_info,
                                      "true_s": config.sim_latency_s if config.source == "sim" else None},
                  "n_frames": summary.n_frames, "size": list(config.size), "files": files,
                  "fixture": source.fixture.record(),
                  "config": config_summary(config),
                  "faults": processor.faults.summary(records, source.faults()),
                  "distortion_flag": processor.distortion_record.summary()}
        if processor.roi is not None:
            result["tag_roi"] = {"crops": processor.roi.crops, "whole_frame": processor.roi.fallbacks}
        if config.record:
            result["recording"] = {"lossless": lossless, "lossless_file": files.get("comparison.mkv")}
        write_frames(out_dir / "registration_frames.csv", rows)
        write_json(out_dir / "registration.json", result)
        return result
    finally:
        if recorder is not None:
            recorder.close(keep=False)
        if exporter is not None:
            exporter.video.close(keep=False)
        if processor is not None:
            processor.release()
        if source is not None:
            source.close()
        if own_ctx:
            ctx.release()
