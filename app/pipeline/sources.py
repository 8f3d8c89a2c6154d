"""Where frames and tracker records come from: the simulated lab, a recording, live devices.

Every source gives the pipeline the same things: ``camera`` (intrinsics), ``fixture``,
``board2world`` (fixture in the transmitter frame), ``cam2receiver``, ``tracker``
(a :class:`TrackerStream`) and ``frames()`` yielding ``(Frame, truth_cam2world or None)``.

The simulated source runs the real chain: the receiver follows a head trajectory through
the simulated lab (distortion, coil errors, noise) into the FOB emulator, whose bytes the
FOB driver reads over the in-process transport, stamping each record with the (simulated)
host clock; the camera rigidly mounted on the receiver renders the lab at the same clock.
"""
from __future__ import annotations

from pathlib import Path
from typing import Iterator

import numpy as np

from arreg.app.pipeline.config import PipelineConfig, load_transform
from arreg.app.pipeline.rig import Rig
from arreg.app.pipeline.tracker_stream import TrackerStream
from arreg.app.render.sensor import SensorModel
from arreg.app.render.sim_camera import SimulatedCamera
from arreg.calib.errors import InputError
from arreg.calib.transforms import invert_transform, transform_from_pq
from arreg.tracking.camera.model import CameraModel, load_camera
from arreg.tracking.camera.frame_sources import Frame, VideoFileSource
from arreg.tracking.fob.driver import FobConfig, FobDriver
from arreg.tracking.fob.emulator import FobEmulator
from arreg.tracking.fob.log import read_log
from arreg.tracking.fob.pose_sources import TrajectorySource, load_lab
from arreg.tracking.fob.trajectory import read_trajectory
from arreg.tracking.fob.transport import InProcessSerial
from arreg.tracking.landmarks.layout import load_fixture

DEFAULT_SENSOR = SensorModel(blur_sigma_px=0.6, read_noise=2.0, shot_noise=0.3)
LEAD_IN_S = 0.5  # tracker records before the first frame (interpolation needs a record on each side)


def camera_from(value, size) -> CameraModel:
    """A CameraModel given as one or as a camera JSON path, checked against the frame size (w, h)."""
    cam = load_camera(value) if isinstance(value, (str, bytes)) or hasattr(value, "__fspath__") else value
    if cam.size != tuple(size):
        raise InputError(str(value) if not isinstance(value, CameraModel) else None, "size",
                         f"camera intrinsics are for {cam.width}x{cam.height}, frames are {size[0]}x{size[1]}")
    return cam


def transform_from_value(value, key: str) -> np.ndarray:
    """A (4, 4) given as an array or as a JSON path holding ``key`` (:func:`load_transform`)."""
    return load_transform(value, key) if isinstance(value, str) else np.asarray(value, float)


class SimSource:
    """Rendered lab frames + FOB emulator records (see module docstring)."""

    def __init__(self, config: PipelineConfig, ctx=None):
        self.config = config
        self.fps = config.fps
        self.rig = Rig.default() if config.rig == "pipeline" else Rig.from_head_rig(
            None if config.rig == "head" else config.rig)
        self.fixture = load_fixture()
        w, h = config.size
        # Same horizontal field of view at every size: 1280x720 sees the board with more pixels.
        self.true_camera = (camera_from(config.sim_camera, config.size) if config.sim_camera is not None
                            else camera_from(self.rig.camera, config.size) if self.rig.camera is not None
                            else CameraModel.from_fov(w, h, config.hfov_deg))
        self.camera = self.true_camera if config.camera is None else camera_from(config.camera, config.size)
        self.true_cam2receiver = self.rig.cam2receiver
        self.cam2receiver = self.true_cam2receiver if config.cam2receiver is None else transform_from_value(
            config.cam2receiver, "cam2receiver")
        self.board2world = self.rig.board2world if config.board2world is None else transform_from_value(
            config.board2world, "board2transmitter")
        self.sim_camera = SimulatedCamera(self.true_camera, self.fixture, self.rig.sensor or DEFAULT_SENSOR,
                                          self.rig.room2world,
                                          self.rig.board2room, ctx=ctx, seed=config.seed)
        self.lab = load_lab(config.lab)
        duration = config.n_frames / config.fps + 2 * LEAD_IN_S + abs(config.sim_latency_s) + 1.0
        self.trajectory = (read_trajectory(config.trajectory) if config.trajectory != "fixture"
                           else self.rig.receiver_trajectory(max(duration, 10.0)))
        self.tracker, self.t0_s = self._record_tracker(duration)

    def _record_tracker(self, duration_s: float) -> tuple[TrackerStream, float]:
        rng = np.random.default_rng(self.config.seed)
        emulator = FobEmulator(TrajectorySource(self.trajectory, self.lab, rng))
        driver = FobDriver(InProcessSerial(emulator), FobConfig())
        driver.initialize()
        n = int(np.ceil(duration_s * emulator.measurement_rate_hz))
        readings = list(driver.readings(n))
        driver.close()
        t = np.array([r.t_host_s for r in readings])
        pos = np.array([r.position_m for r in readings])
        quat = np.array([r.quat_wxyz for r in readings])
        t0 = t[0] + LEAD_IN_S + max(0.0, self.config.sim_latency_s)
        t = t + self.config.sim_latency_s  # the records' stamps arrive late by the true latency
        keep = np.ones(len(t), bool)
        for start, length in self.config.dropouts:
            keep &= ~((t >= t0 + start) & (t < t0 + start + length))
        c = self.config
        latency = 0.0 if c.tracker_latency_s is None else c.tracker_latency_s
        return TrackerStream(t[keep], pos[keep], quat[keep], latency, c.max_tracker_gap_s), t0

    def true_cam2world(self, t_s) -> np.ndarray:
        """TRUE camera pose(s) (..., 4, 4) at host time(s) ``t_s``."""
        p, q = self.trajectory.at(t_s)
        return transform_from_pq(p, q) @ self.true_cam2receiver

    def _image(self, t_s: float, rng: np.random.Generator) -> np.ndarray:
        c = self.config
        if c.motion_blur_samples <= 1:
            return self.sim_camera.capture(invert_transform(self.true_cam2world(t_s)), rng)
        times = t_s + np.linspace(-c.exposure_s / 2, c.exposure_s / 2, c.motion_blur_samples)
        acc = sum(self.sim_camera.render_ideal(invert_transform(self.true_cam2world(t))).astype(np.float32)
                  for t in times)
        ideal = np.clip(acc / len(times) + 0.5, 0, 255).astype(np.uint8)
        return self.sim_camera.sensor.apply(ideal, rng)

    def frames(self) -> Iterator[tuple[Frame, np.ndarray]]:
        rng = np.random.default_rng(self.config.seed + 1)
        dropped = set(self.config.drop_frames)
        for i in range(self.config.n_frames):
            if i in dropped:
                continue  # the camera lost it: never delivered (the next frame comes late)
            t = self.t0_s + i / self.config.fps
            yield Frame(i, t, self._image(t, rng)), self.true_cam2world(t)

    def close(self) -> None:
        self.sim_camera.renderer.release()


class RecordingSource:
    """A recorded video + tracker log (``arreg fob record``), with a calibration folder already
    resolved into the configuration (:func:`arreg.app.pipeline.config.resolve_calib_dir`).

    Frame ``i`` is at host time: row ``i`` of ``frame_times.csv`` beside the video if there is
    one (``arreg run --save-source`` and live runs write it), else ``video_t0_s + i / fps``
    with the log's ``video_t0_s`` / ``video_fps`` metadata (default: its first record time and
    the container's rate). Frame times must increase (a row going backwards is a one-line
    error naming it). A video and a ``frame_times.csv`` that disagree in length are not an
    error: the frames that have a time are processed, and :meth:`faults` counts the rest
    (``frames_without_time``: decoded, not processed; ``times_without_frame``).
    """

    def __init__(self, config: PipelineConfig, ctx=None):
        if not (config.video and config.tracker_log):
            raise InputError(None, "recording", "needs --video FILE and --tracker-log FILE")
        self.config = config
        self.fixture = load_fixture()
        self.video = VideoFileSource(config.video)
        log = read_log(config.tracker_log)
        if len(log) < 2:
            raise InputError(config.tracker_log, None, "fewer than two tracker records")
        latency = 0.0 if config.tracker_latency_s is None else config.tracker_latency_s
        self.tracker = TrackerStream.from_log(log, latency_s=latency, max_gap_s=config.max_tracker_gap_s)
        self.t0_s = float(log.meta.get("video_t0_s", log.t_host_s[0]))
        # The container's rate is rounded (30000/1001 etc.); the log's own value is exact.
        self.fps = float(log.meta.get("video_fps", self.video.fps))
        self.frame_times = _frame_times(Path(config.video).with_name("frame_times.csv"))
        self._decoded, self._complete = 0, False
        if config.camera is None or config.cam2receiver is None or config.board2world is None:
            raise InputError(None, "--calib", "a recording needs camera.json and head_camera.json")
        self.camera = camera_from(config.camera, config.size)
        self.cam2receiver = transform_from_value(config.cam2receiver, "cam2receiver")
        self.board2world = transform_from_value(config.board2world, "board2transmitter")

    def frames(self) -> Iterator[tuple[Frame, None]]:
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
            yield Frame(frame.index, t, frame.image), None
        self._complete = True

    def faults(self) -> dict:
        """The video against its frame times, after :meth:`frames` (see the class docstring);
        ``complete`` is False when the run stopped at ``n_frames`` before the video's end."""
        rows = None if self.frame_times is None else len(self.frame_times)
        timed = self._decoded if rows is None else min(self._decoded, rows)
        return {"frames": self._decoded, "timestamps": rows, "frames_without_time": self._decoded - timed,
                "times_without_frame": max(0, rows - self._decoded) if rows is not None and self._complete else 0,
                "complete": self._complete}

    def close(self) -> None:
        pass


def _frame_times(path: Path) -> np.ndarray | None:
    if not path.is_file():
        return None
    lines = path.read_text(encoding="utf-8").splitlines()
    if not lines or lines[0].strip() != "frame,t_host_s":
        raise InputError(path, "line 1", "header must be frame,t_host_s")
    times = []
    for n, line in enumerate(lines[1:], 2):
        try:
            i, t = line.split(",")
            if int(i) != n - 2:
                raise ValueError
            times.append(float(t))
        except ValueError:
            raise InputError(path, f"line {n}", "expected consecutive 'frame,t_host_s' rows") from None
        if not np.isfinite(times[-1]) or (len(times) > 1 and times[-1] <= times[-2]):
            raise InputError(path, f"line {n}", "frame time does not increase (frames must come in time order)")
    return np.array(times)


def open_source(config: PipelineConfig, ctx=None):
    if config.source == "sim":
        return SimSource(config, ctx)
    if config.source == "recording":
        return RecordingSource(config, ctx)
    from arreg.app.pipeline.live import LiveSource  # opens devices: only when asked for
    return LiveSource(config, ctx)

