"""Live devices: a camera (OpenCV capture index) and a Flock of Birds on a serial port.

Frames are stamped with the host clock the tracker driver uses (``time.monotonic``, or a
``sim://`` port's simulated clock) when the capture returns them; after each frame the
tracker stream is read until it holds a record past ``frame time + latency`` (or
``max_tracker_gap_s`` passes, which marks the frame a dropout). The headless OpenCV build
has no window, so what the pipeline shows goes to files: the run's comparison videos, and
``source/`` (frames, tracker log, frame times, calibration), replayable with ``--video``.
The latency must be given (``--latency``): estimate it once on such a replay with
``--latency auto``.
"""
from __future__ import annotations

import time
from typing import Iterator

import cv2
import numpy as np

from arreg.app.pipeline.config import PipelineConfig
from arreg.app.pipeline.sources import camera_from, transform_from_value
from arreg.app.pipeline.tracker_stream import TrackerStream
from arreg.calib.errors import InputError
from arreg.tracking.camera.frame_sources import Frame
from arreg.tracking.fob.driver import FobConfig, FobDriver, open_port
from arreg.tracking.landmarks.layout import load_fixture

WINDOW_S = 2.0  # tracker history kept for interpolation


def open_capture(index: int, size: tuple[int, int]):
    """``cv2.VideoCapture(index)`` asked for ``size`` (width, height); InputError (one line) when
    no camera opens there. OpenCV's own warnings about the failed open are silenced for the
    call: the error says it once. Frames of another size are refused per frame by
    :meth:`LiveSource.frames` (a camera may ignore the request)."""
    level = cv2.utils.logging.getLogLevel()
    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)
    try:
        capture = cv2.VideoCapture(int(index))
        opened = capture.isOpened()
    finally:
        cv2.utils.logging.setLogLevel(level)
    if not opened:
        capture.release()
        raise InputError(f"camera {index}", None, "cannot open the camera (no such device, or it is busy)")
    capture.set(cv2.CAP_PROP_FRAME_WIDTH, size[0])
    capture.set(cv2.CAP_PROP_FRAME_HEIGHT, size[1])
    return capture


class LiveSource:
    def __init__(self, config: PipelineConfig, ctx=None):
        if config.tracker_latency_s is None:
            raise InputError(None, "--latency", "a live run needs a fixed latency in seconds "
                                                "(estimate it on the saved source with --video ... --latency auto)")
        if config.camera is None or config.cam2receiver is None or config.board2world is None:
            raise InputError(None, "--calib", "a live run needs camera.json and head_camera.json")
        self.config = config
        self.fps = config.fps
        self.fixture = load_fixture()
        self.camera = camera_from(config.camera, config.size)
        self.cam2receiver = transform_from_value(config.cam2receiver, "cam2receiver")
        self.board2world = transform_from_value(config.board2world, "board2transmitter")
        self.capture = open_capture(config.camera_index, config.size)
        try:
            port = open_port(config.port)
        except BaseException:
            self.capture.release()
            raise
        self.clock = getattr(port, "monotonic", time.monotonic)
        self.driver = FobDriver(port, FobConfig())
        self.driver.initialize()
        self._stream = self.driver.readings()
        self._t: list[float] = []
        self._p: list[np.ndarray] = []
        self._q: list[np.ndarray] = []
        self.t0_s = None
        self.tracker = None
        self.history = {"t": [], "p": [], "q": []}
        self._pump_until(self.clock())  # the stream is running before the first frame is taken

    def _pump_until(self, t_needed: float) -> None:
        deadline = self.clock() + self.config.max_tracker_gap_s + 0.5
        while (not self._t or self._t[-1] < t_needed) and self.clock() < deadline:
            r = next(self._stream)
            self._t.append(r.t_host_s), self._p.append(r.position_m), self._q.append(r.quat_wxyz)
        while self._t and self._t[0] < t_needed - WINDOW_S:
            self._t.pop(0), self._p.pop(0), self._q.pop(0)

    def frames(self) -> Iterator[tuple[Frame, None]]:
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
            self._pump_until(t + c.tracker_latency_s + 0.02)
            self._record_new()
            if len(self._t) >= 2:
                self.tracker = TrackerStream(np.array(self._t), np.array(self._p), np.array(self._q),
                                             c.tracker_latency_s, c.max_tracker_gap_s)
            yield Frame(i, t, cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)), None

    def _record_new(self) -> None:
        """Keep every record for the saved tracker log (the interpolation window drops old ones)."""
        h = self.history
        last = h["t"][-1] if h["t"] else -np.inf
        for t, p, q in zip(self._t, self._p, self._q):
            if t > last:
                h["t"].append(t), h["p"].append(p), h["q"].append(q)

    def recorded_tracker(self) -> TrackerStream | None:
        """Every record the run read (None with fewer than two)."""
        h = self.history
        if len(h["t"]) < 2:
            return None
        return TrackerStream(np.array(h["t"]), np.array(h["p"]), np.array(h["q"]),
                             max_gap_s=self.config.max_tracker_gap_s)

    def close(self) -> None:
        self.driver.close()
        self.capture.release()
