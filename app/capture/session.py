"""``arreg capture``: a live camera and a tracker recorded together, for calibration and replay.

A real lab needs a recording before it has any calibration: the board filmed from many views
for the intrinsics, and held still at stations while the tracker reads the head, for
head-to-camera. :func:`capture_session` writes what the pipeline's own ``source/`` holds::

    DIR/video.mkv         FFV1, lossless (what is measured must not be re-encoded)
    DIR/frame_times.csv   host time of every frame (the tracker's clock)
    DIR/tracker_log.csv   every reading, with the sender's stamps when it sends them

Frames are stamped with the tracker's host clock when the capture returns them, and after
each frame the tracker is read until it has a reading past that time, exactly as the live
pipeline does (:class:`arreg.tracking.tracker_history.TrackerHistory`), so
``arreg calibrate camera --video DIR/video.mkv``, ``arreg calibrate head-camera --video
DIR/video.mkv --tracker-log DIR/tracker_log.csv`` and ``arreg run --video DIR/video.mkv
--tracker-log DIR/tracker_log.csv --calib CALIB`` pair frames and poses by time. Nothing is
left half-written: the files appear when the capture ends (its frame count, the camera
stopping, Ctrl-C or SIGTERM), and a failed capture leaves no folder it made.
"""
from __future__ import annotations

import os
import shutil
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable

import cv2

from arreg.app.pipeline.frame_times import write_frame_times
from arreg.app.pipeline.recording import VideoWriter
from arreg.calib.errors import InputError
from arreg.tracking.camera.live_capture import open_capture
from arreg.tracking.fob.log import write_log
from arreg.tracking.tracker_history import TrackerHistory
from arreg.tracking.tracker_port import open_tracker

PUMP_MARGIN_S = 0.02  # read the tracker this far past each frame's time
MAX_TRACKER_WAIT_S = 1.0  # a frame waits no longer than this for the tracker


@dataclass(frozen=True)
class CaptureSummary:
    """What a capture wrote."""

    folder: str
    frames: int
    readings: int
    duration_s: float
    fps_measured: float
    tracker_rate_hz: float
    port: str
    camera_index: int
    ended_by: str  # "count", "camera stopped" or "interrupted"
    tracker_health: dict

    def to_json(self) -> dict:
        return asdict(self)

    def line(self) -> str:
        return (f"wrote {self.frames} frames ({self.fps_measured:.1f} fps) and {self.readings} tracker readings "
                f"({self.tracker_rate_hz:.1f} Hz) to {self.folder} in {self.duration_s:.1f} s ({self.ended_by})")


def check_output_folder(folder: str | os.PathLike) -> Path:
    """``folder`` when a capture may be written there: new, or an existing empty folder."""
    path = Path(folder)
    if path.exists() and not path.is_dir():
        raise InputError(path, None, "exists and is not a folder")
    if path.is_dir() and any(path.iterdir()):
        raise InputError(path, None, "is not empty: a capture goes into a new or empty folder (nothing is overwritten)")
    if not path.parent.is_dir():
        raise InputError(path, None, f"folder {str(path.parent)!r} does not exist")
    return path


def capture_session(camera_index: int, port: str, folder: str | os.PathLike, n_frames: int | None,
                    size: tuple[int, int] = (640, 480), fps: float = 30.0, timeout_s: float | None = None,
                    on_frame: Callable[[int], None] | None = None) -> CaptureSummary:
    """Record ``n_frames`` frames (None: until Ctrl-C / SIGTERM as KeyboardInterrupt or the
    camera stops) of camera ``camera_index`` and the tracker at ``port``; see the module docstring.

    ``fps`` is the rate the video file declares (the true times are in ``frame_times.csv``);
    ``on_frame(i)`` is called after each frame is stored.
    """
    if n_frames is not None and n_frames < 1:
        raise InputError(None, "--frames", f"must be at least 1, got {n_frames}")
    out = check_output_folder(folder)
    made = not out.exists()
    capture = open_capture(camera_index, size)
    tracker = video = None
    times: list[float] = []
    ended_by = "count"
    try:
        tracker = open_tracker(port, timeout_s=timeout_s)
        history = TrackerHistory(tracker)
        history.pump_until(tracker.clock(), MAX_TRACKER_WAIT_S)  # streaming before the first frame
        out.mkdir(exist_ok=True)
        video = VideoWriter(out / "video.mkv", size, fps, "ffv1")
        started = time.monotonic()
        try:
            while n_frames is None or len(times) < n_frames:
                ok, bgr = capture.read()
                t = tracker.clock()
                if not ok:
                    ended_by = "camera stopped"
                    break
                if bgr.shape[1::-1] != tuple(size):
                    raise InputError(f"camera {camera_index}", f"frame {len(times)}",
                                     f"is {bgr.shape[1]}x{bgr.shape[0]}, asked for {size[0]}x{size[1]} (--size)")
                video.write(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
                times.append(t)
                history.pump_until(t + PUMP_MARGIN_S, MAX_TRACKER_WAIT_S)
                if on_frame is not None:
                    on_frame(len(times) - 1)
        except KeyboardInterrupt:
            ended_by = "interrupted"
        duration = time.monotonic() - started
        if not times:
            raise InputError(f"camera {camera_index}", None, "delivered no frame")
        readings = history.readings()
        video.close(keep=True)
        video = None
        write_frame_times(out / "frame_times.csv", times)
        write_log(out / "tracker_log.csv", readings, {**tracker.meta(), "port": port,
                                                       "video_t0_s": repr(times[0]), "video_fps": repr(float(fps))})
        health = tracker.health()
    except BaseException:
        if video is not None:
            video.close(keep=False)
        if made and out.is_dir():
            shutil.rmtree(out)
        raise
    finally:
        capture.release()
        if tracker is not None:
            tracker.close()
    span = times[-1] - times[0]
    t_readings = readings.t_host_s
    tracker_span = float(t_readings[-1] - t_readings[0]) if len(readings) > 1 else 0.0
    return CaptureSummary(str(out), len(times), len(readings), round(duration, 3),
                          round((len(times) - 1) / span, 3) if span > 0 else 0.0,
                          round((len(readings) - 1) / tracker_span, 3) if tracker_span > 0 else 0.0,
                          port, int(camera_index), ended_by,
                          {k: health[k] for k in ("events", "dropped") if k in health})

