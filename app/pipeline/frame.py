"""One frame through the pipeline: tracker reading -> landmarks -> every variant's pose ->
overlay render + composite -> misregistration.

The work splits in two so frames can overlap (:mod:`arreg.app.pipeline.schedule`):
:meth:`FrameProcessor.sense` (tags and grid features of the frame: no GL, no state shared with
the rest) and :meth:`FrameProcessor.finish` (correction, render, composite, measurement: the
GL context's thread).

Timing (seconds per frame, by stage): ``detect`` (the tracker reading, which may predict the
tag crop, + tags + grid features, wherever it ran), ``detect_wait`` (the GL thread blocked on
the worker; 0 sequential), ``correct`` (table, hybrid/PnP for all variants, the distortion
flag's own PnP: :mod:`arreg.app.pipeline.distortion_flag`), ``render`` (GL
draw of every variant's overlay), ``readback``, ``composite``, ``measure``; ``total`` is the GL
thread's time on the frame: the reading, the detection (sequential) or the wait for it
(overlap), and the rest.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import cv2
import numpy as np

from arreg.app.pipeline.config import PipelineConfig
from arreg.app.pipeline.distortion_flag import DistortionFlag
from arreg.app.pipeline.distortion_score import DistortionRecord
from arreg.app.pipeline.faults import FaultMarker
from arreg.app.pipeline.hybrid import correction_landmarks, usable_detections
from arreg.app.pipeline.measure import FeatureFinder, Observed, measure
from arreg.app.pipeline.overlay import Overlay, composite_sparse, prepare_composite
from arreg.app.pipeline.roi import RoiDetector
from arreg.app.pipeline.sources.base import Source, SourceFrame
from arreg.app.pipeline.tracker_stream import OK, FrameReading
from arreg.app.pipeline.variants import Variants, model_bases
from arreg.calib import rotations as rot
from arreg.calib.transforms import invert_transform, transform_from_pq
from arreg.tracking.landmarks.apriltags import TagDetector

STAGES = ("detect", "detect_wait", "correct", "render", "readback", "composite", "measure", "total")


def make_detector(config: PipelineConfig, width: int) -> TagDetector:
    """pyapriltags with quad decimation 3 at 640 px wide (scaled with the width, at most 5), one
    thread: on the rig's frames decimation 3 finds the same tags with the same corner accuracy
    as 2 in about half the time; corners are refined at full resolution."""
    decimate = config.tag_decimate if config.tag_decimate else min(5.0, 3.0 * width / 640)
    return TagDetector(decimate=decimate, threads=config.tag_threads)


@dataclass
class Sensed:
    """What :meth:`FrameProcessor.sense` found in one frame: usable tag detections, the
    observed grid features and its own duration (s)."""

    detections: list
    observed: Observed
    detect_s: float


@dataclass
class FrameResult:
    """One frame through every variant: its ``registration_frames.csv`` rows, composited RGB
    images and per-feature errors (px, mm) by variant, stage times (s),
    frame-in to composited-out time (s) of the latency variant and, of that, time spent
    taking the next frame from the source (overlap only)."""

    rows: list[dict]
    images: dict[str, np.ndarray]
    errors: dict[str, tuple[np.ndarray, np.ndarray]]
    stage_s: dict[str, float]
    latency_s: float
    latency_source_s: float = 0.0
    distortion: object = None  # the frame's DistortionCheck, None when it could not be tested


class FrameProcessor:
    """The per-frame work, with the objects it keeps between frames (detector, overlay renderer).

    Parameters
    ----------
    config : the run's settings (hold-out tags, overlay samples, tag crop).
    source : where frames and readings come from.
    variants : the poses compared.
    detector : AprilTag detector.
    ctx : the GL context (this object's GL calls must stay on the thread that made it).
    latency_s : the tracker's stamp is this much later than the camera's for the same instant.
    """

    def __init__(self, config: PipelineConfig, source: Source, variants: Variants, detector: TagDetector, ctx,
                 latency_s: float):
        self.config, self.source, self.variants, self.detector = config, source, variants, detector
        self.latency_s = float(latency_s)
        self.finder = FeatureFinder(source.fixture, source.camera, config.held_out_tags())
        self.overlay = Overlay(ctx, source.camera, source.fixture, source.board2world, config.overlay_samples)
        prepare_composite()
        self.faults = FaultMarker(source.fps)
        self.roi = RoiDetector(detector, source.camera, source.fixture, source.board2world) if config.tag_roi else None
        names = variants.names
        self.latency_variant = next((n for n in names if "+" in n or n == "vision"), names[0])
        # the distortion flag judges the first model the variants use, else the first loaded, else
        # the raw tracker
        judged = next(iter(model_bases(names)), next(iter(variants.models), None))
        self.distortion = DistortionFlag(variants.models.get(judged), judged or "raw", source.cam2receiver,
                                         source.board2world, source.camera)
        self.distortion_record = DistortionRecord(self.distortion.record())
        self._truth_receiver2cam = self._true_receiver2cam(source)

    @staticmethod
    def _true_receiver2cam(source: Source) -> np.ndarray | None:
        """Where the TRUE receiver sits in the camera frame (simulation: the rig's truth, which a
        run given an estimated ``cam2receiver`` does not use); None elsewhere."""
        from arreg.app.pipeline.sources.simulated import SimSource

        return invert_transform(source.true_cam2receiver) if isinstance(source, SimSource) else None

    def _true_error_m(self, check, truth: np.ndarray | None) -> float:
        """TRUE position error (m) of the corrected reading ``check`` judged; NaN without truth."""
        if check is None or truth is None or self._truth_receiver2cam is None:
            return float("nan")
        return float(np.linalg.norm(check.corrected_m - (truth @ self._truth_receiver2cam)[:3, 3]))

    def tracker_reading(self, t_s: float) -> FrameReading:
        """The raw tracker reading for frame time ``t_s``. Read on the GL thread as the frame
        arrives: a live source reads its device until the reading exists."""
        return self.source.reading_at(t_s + self.latency_s)

    def _detect(self, gray: np.ndarray, reading: FrameReading):
        """Tags: in the crop the raw tracker pose predicts (:mod:`arreg.app.pipeline.roi`), else the whole frame."""
        if self.roi is None:
            return self.detector.detect(gray, self.source.camera)
        pred = (transform_from_pq(reading.position_m, reading.quat_wxyz) @ self.source.cam2receiver
                if reading.status == OK else None)
        return self.roi.detect(gray, pred)

    def sense(self, item: SourceFrame, reading: FrameReading) -> Sensed:
        """Tags and grid features of one frame. No GL and no state shared with :meth:`finish`
        (the detector and the crop counters are touched by one thread at a time), so it may run
        on the worker thread while the GL thread finishes the previous frame."""
        t0 = time.perf_counter()
        gray = cv2.cvtColor(item.frame.image, cv2.COLOR_RGB2GRAY)
        dets = usable_detections(self._detect(gray, reading), self.source.camera)
        observed = self.finder.observe(gray, dets)
        return Sensed(dets, observed, time.perf_counter() - t0)

    def process(self, item: SourceFrame) -> FrameResult:
        """One frame, every stage on this thread."""
        t_in = time.perf_counter()
        reading = self.tracker_reading(item.frame.t_s)
        sensed = self.sense(item, reading)
        return self.finish(item, reading, sensed, t_in, time.perf_counter() - t_in - sensed.detect_s)

    def finish(self, item: SourceFrame, reading: FrameReading, sensed: Sensed, t_in: float, read_s: float,
               wait_s: float | None = None) -> FrameResult:
        """Correction, render, composite and measurement of a sensed frame (the GL thread).

        ``t_in``: the frame's arrival (perf_counter, s); ``read_s``: the tracker reading's time;
        ``wait_s``: time this thread blocked on the worker's :meth:`sense`, None when it ran the
        sensing itself."""
        frame, truth = item.frame, item.truth_cam2world
        src, cam = self.source, self.source.camera
        stage = dict.fromkeys(STAGES, 0.0)
        dets, observed = sensed.detections, sensed.observed
        t1 = time.perf_counter()
        landmarks = correction_landmarks(dets, src.fixture, cam, self.config.held_out_tags())
        poses = self.variants.poses(reading, landmarks, truth)
        check = self.distortion.check(reading, landmarks)
        t2 = time.perf_counter()
        true_error_m = self._true_error_m(check, truth)
        self.distortion_record.add(check, true_error_m)
        nan = float("nan")
        distortion_mm = {"distortion_disagreement_mm": nan if check is None else 1000 * check.disagreement_m,
                         "distortion_threshold_mm": nan if check is None else 1000 * check.threshold_m,
                         "distortion_true_error_mm": 1000 * true_error_m}
        flags = ";".join(self.faults.flags(frame.t_s, reading.status, len(landmarks),
                                           {p.status for p in poses.values()}, check is not None and check.flagged))
        stage["detect"], stage["detect_wait"], stage["correct"] = read_s + sensed.detect_s, wait_s or 0.0, t2 - t1
        rows, images, errors, latency = [], {}, {}, float("nan")
        truth_q = None if truth is None else rot.quat_from_matrix(truth[:3, :3])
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
            row, px, mm = measure(observed, vp.cam2world, cam, src.board2world, truth, truth_q)
            stage["measure"] += time.perf_counter() - te
            rows.append({"frame": frame.index, "t_s": frame.t_s, "variant": name, "status": vp.status,
                         "n_landmarks_used": vp.n_landmarks_used, **row, "flags": flags, **distortion_mm})
            images[name], errors[name] = out, (px, mm)
        before = read_s + (sensed.detect_s if wait_s is None else wait_s)
        stage["total"] = before + time.perf_counter() - t1
        return FrameResult(rows, images, errors, stage, latency, distortion=check)

    def release(self) -> None:
        self.overlay.release()
