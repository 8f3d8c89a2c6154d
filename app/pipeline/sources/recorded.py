"""A recording as a pipeline source: a video file, its tracker log and a calibration.

Frame ``i`` is at host time: row ``i`` of ``frame_times.csv`` beside the video if there is
one (``arreg run --save-source`` and live runs write it), else ``video_t0_s + i / fps`` with
the log's ``video_t0_s`` / ``video_fps`` metadata (default: its first record time and the
container's rate). Frame times must increase (a row going backwards is a one-line error
naming it). A video and a ``frame_times.csv`` that disagree in length are not an error: the
frames that have a time are processed, and :meth:`RecordingSource.faults` counts the rest
(``frames_without_time``: decoded, not processed; ``times_without_frame``).
"""
from __future__ import annotations

from pathlib import Path
from typing import Iterator

from arreg.app.pipeline.config import PipelineConfig, check_camera_size
from arreg.app.pipeline.frame_times import read_frame_times
from arreg.app.pipeline.sources.base import SourceFrame
from arreg.app.pipeline.tracker_stream import FrameReading, TrackerStream
from arreg.calib.errors import InputError
from arreg.tracking.camera.frame_sources import Frame, VideoFileSource
from arreg.tracking.fob.log import read_log


class RecordingSource:
    """A recorded video + tracker log (``arreg fob record``), with a calibration folder already
    resolved into the configuration (:func:`arreg.app.pipeline.config.resolve_calib_dir`)."""

    def __init__(self, config: PipelineConfig, ctx=None):
        if not (config.video and config.tracker_log):
            raise InputError(None, "recording", "needs --video FILE and --tracker-log FILE")
        self.config = config
        self.fixture = config.fixture
        self.video = VideoFileSource(config.video)
        log = read_log(config.tracker_log)
        if len(log) < 2:
            raise InputError(config.tracker_log, None, "fewer than two tracker records")
        self._records = TrackerStream.from_readings(log.readings, max_gap_s=config.max_tracker_gap_s)
        self.t0_s = float(log.meta.get("video_t0_s", log.readings.t_host_s[0]))
        # The container's rate is rounded (30000/1001 etc.); the log's own value is exact.
        self.fps = float(log.meta.get("video_fps", self.video.fps))
        self.frame_times = read_frame_times(Path(config.video).with_name("frame_times.csv"))
        self._decoded, self._complete = 0, False
        if config.camera is None or config.cam2receiver is None or config.board2world is None:
            raise InputError(None, "--calib", "a recording needs camera.json and head_camera.json")
        self.camera = check_camera_size(config.camera, config.size, config.files.get("camera"))
        self.cam2receiver, self.board2world = config.cam2receiver, config.board2world

    def frames(self) -> Iterator[SourceFrame]:
        self._decoded, self._complete = 0, False
        times = self.frame_times
        for frame in self.video:
            if frame.index >= self.config.n_frames:
                return
            self._decoded += 1
            if times is not None and frame.index >= len(times):
                continue  # decoded to be counted; without a time it cannot be paired with the tracker
            if frame.image.shape[1::-1] != self.camera.size:
                raise InputError(self.config.video, f"frame {frame.index}",
                                 f"is {frame.image.shape[1]}x{frame.image.shape[0]}, camera is "
                                 f"{self.camera.width}x{self.camera.height}")
            t = self.t0_s + frame.index / self.fps if times is None else times[frame.index]
            yield SourceFrame(Frame(frame.index, t, frame.image))
        self._complete = True

    def reading_at(self, t_s: float) -> FrameReading:
        return self._records.reading_at(t_s)

    def tracker_records(self) -> TrackerStream:
        return self._records

    def faults(self) -> dict:
        """The video against its frame times, after :meth:`frames` (see the module docstring);
        ``complete`` is False when the run stopped at ``n_frames`` before the video's end."""
        rows = None if self.frame_times is None else len(self.frame_times)
        timed = self._decoded if rows is None else min(self._decoded, rows)
        return {"frames": self._decoded, "timestamps": rows, "frames_without_time": self._decoded - timed,
                "times_without_frame": max(0, rows - self._decoded) if rows is not None and self._complete else 0,
                "complete": self._complete}

    def close(self) -> None:
        pass
