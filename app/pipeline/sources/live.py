"""Live devices as a pipeline source: a camera (OpenCV capture index) and a tracker (``--port``:
a Flock of Birds or ``igtl://HOST:PORT/DEVICE``, :func:`arreg.tracking.tracker_port.open_tracker`).

Frames are stamped with the host clock the tracker driver uses (``time.monotonic``, or a
``sim://`` port's simulated clock) when the capture returns them. The reading for a time is
asked for after its frame arrived: the tracker is read until it holds a record past that
time (or ``max_tracker_gap_s`` passes, which makes the frame a dropout), then interpolated
over the batches of the last :data:`WINDOW_S` seconds. The headless OpenCV build has no window,
so what the pipeline shows goes to files: the run's comparison videos, and ``source/``
(frames, tracker log, frame times, calibration), replayable with ``--video``. The latency
must be given (``--latency``): estimate it once on such a replay with ``--latency auto``.
"""
from __future__ import annotations

from typing import Iterator

import cv2

from arreg.app.pipeline.config import PipelineConfig, check_camera_size
from arreg.app.pipeline.sources.base import SourceFrame
from arreg.app.pipeline.tracker_stream import OUT_OF_SPAN, FrameReading, TrackerStream
from arreg.calib.errors import InputError
from arreg.tracking.camera.frame_sources import Frame
from arreg.tracking.camera.live_capture import open_capture
from arreg.tracking.tracker_history import TrackerHistory
from arreg.tracking.tracker_port import open_tracker

WINDOW_S = 2.0  # tracker history interpolated over
PUMP_MARGIN_S = 0.02  # read records this far past the time asked for


class LiveSource:
    """A camera and a tracker read as the frames come (see the module docstring)."""

    def __init__(self, config: PipelineConfig, ctx=None):
        if config.tracker_latency_s is None:
            raise InputError(None, "--latency", "a live run needs a fixed latency in seconds "
                                                "(estimate it on the saved source with --video ... --latency auto)")
        if config.camera is None or config.cam2receiver is None or config.board2world is None:
            raise InputError(None, "--calib", "a live run needs camera.json and head_camera.json")
        self.config = config
        self.fps = config.fps
        self.fixture = config.fixture
        self.camera = check_camera_size(config.camera, config.size, config.files.get("camera"))
        self.cam2receiver, self.board2world = config.cam2receiver, config.board2world
        self.capture = open_capture(config.camera_index, config.size)
        try:
            self.driver = open_tracker(config.port)
        except BaseException:
            self.capture.release()
            raise
        self.clock = self.driver.clock
        self.history = TrackerHistory(self.driver)
        self.t0_s = None
        self._pump_until(self.clock())  # the stream is running before the first frame is taken

    def _pump_until(self, t_needed: float) -> None:
        self.history.pump_until(t_needed, self.config.max_tracker_gap_s + 0.5)

    def frames(self) -> Iterator[SourceFrame]:
        c = self.config
        for i in range(c.n_frames):
            ok, bgr = self.capture.read()
            t = self.clock()
            if not ok:
                return  # the camera stopped: end of the run, what was seen is kept
            if bgr.shape[1::-1] != self.camera.size:
                raise InputError(f"camera {c.camera_index}", f"frame {i}",
                                 f"is {bgr.shape[1]}x{bgr.shape[0]}, intrinsics are for "
                                 f"{self.camera.width}x{self.camera.height}")
            self.t0_s = t if self.t0_s is None else self.t0_s
            yield SourceFrame(Frame(i, t, cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)))

    def reading_at(self, t_s: float) -> FrameReading:
        self._pump_until(t_s + PUMP_MARGIN_S)
        window = self._records(t_s - WINDOW_S - PUMP_MARGIN_S)
        return FrameReading.missing(OUT_OF_SPAN) if window is None else window.reading_at(t_s)

    def tracker_records(self) -> TrackerStream | None:
        """Every record the run read (None with fewer than two)."""
        return self._records(None)

    def _records(self, since_s: float | None) -> TrackerStream | None:
        """The records of the batches ending at or after ``since_s`` (all: None), or None with fewer than two."""
        readings = self.history.readings(since_s)
        if len(readings) < 2:
            return None
        return TrackerStream(readings.t_host_s, readings.position_m, readings.quat_wxyz, self.config.max_tracker_gap_s,
                             t_sender_s=readings.t_sender_s, meta=self.driver.meta())

    def faults(self) -> None:
        return None

    def close(self) -> None:
        self.driver.close()
        self.capture.release()
