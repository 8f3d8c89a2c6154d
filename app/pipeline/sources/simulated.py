"""The simulated lab as a pipeline source: rendered frames and FOB records of one head motion.

The simulated source runs the real chain: the receiver follows a head trajectory through
the simulated lab (distortion, coil errors, noise) into the FOB emulator, whose bytes the
FOB driver reads over the in-process transport, stamping each record with the (simulated)
host clock; the camera rigidly mounted on the receiver renders the lab at the same clock.
The TRUE camera pose comes with every frame, for the ``truth`` variant and the pose errors.
"""
from __future__ import annotations

from typing import Iterator

import numpy as np

from arreg.app.pipeline.config import PipelineConfig, check_camera_size
from arreg.app.pipeline.rig import Rig
from arreg.app.pipeline.sources.base import SourceFrame
from arreg.app.pipeline.tracker_stream import FrameReading, TrackerStream
from arreg.app.render.sensor import SensorModel
from arreg.app.render.sim_camera import SimulatedCamera
from arreg.calib.correction.base import CorrectionModel
from arreg.calib.transforms import invert_transform, transform_from_pq
from arreg.tracking.camera.frame_sources import Frame
from arreg.tracking.camera.model import CameraModel
from arreg.tracking.fob.driver import FobConfig, FobDriver
from arreg.tracking.fob.emulator import FobEmulator
from arreg.tracking.fob.pose_sources import TrajectorySource, load_lab
from arreg.tracking.fob.trajectory import read_trajectory
from arreg.tracking.fob.transport import InProcessSerial
from arreg.tracking.readings import TrackerReadings

DEFAULT_SENSOR = SensorModel(blur_sigma_px=0.6, read_noise=2.0, shot_noise=0.3)
LEAD_IN_S = 0.5  # tracker records before the first frame (interpolation needs a record on each side)
QUICK_MODEL_MARGIN_M = 0.12  # a quick model covers the head's region grown by this on every side


class SimSource:
    """Rendered lab frames + FOB emulator records (see the module docstring)."""

    def __init__(self, config: PipelineConfig, ctx=None):
        self.config = config
        self.fps = config.fps
        self.rig = Rig.default() if config.rig == "pipeline" else Rig.from_head_rig(
            None if config.rig == "head" else config.rig)
        self.fixture = config.fixture
        w, h = config.size
        # Same horizontal field of view at every size: 1280x720 sees the board with more pixels.
        true_camera = (config.sim_camera if config.sim_camera is not None
                       else self.rig.camera if self.rig.camera is not None
                       else CameraModel.from_fov(w, h, config.hfov_deg))
        self.true_camera = check_camera_size(true_camera, config.size, config.files.get("sim_camera"))
        self.camera = self.true_camera if config.camera is None else check_camera_size(
            config.camera, config.size, config.files.get("camera"))
        self.true_cam2receiver = self.rig.cam2receiver
        self.cam2receiver = self.true_cam2receiver if config.cam2receiver is None else config.cam2receiver
        self.board2world = self.rig.board2world if config.board2world is None else config.board2world
        self.sim_camera = SimulatedCamera(self.true_camera, self.fixture, self.rig.sensor or DEFAULT_SENSOR,
                                          self.rig.room2world, self.rig.board2room, ctx=ctx, seed=config.seed)
        self.lab = load_lab(config.lab)
        duration = config.n_frames / config.fps + 2 * LEAD_IN_S + abs(config.sim_latency_s) + 1.0
        self.trajectory = (read_trajectory(config.trajectory) if config.trajectory != "fixture"
                           else self.rig.receiver_trajectory(max(duration, 10.0)))
        self._records, self.t0_s = self._record_tracker(duration)

    def _record_tracker(self, duration_s: float) -> tuple[TrackerStream, float]:
        """The emulator's records over ``duration_s`` through the driver, stamped late by the
        simulator's true latency, with the configured dropouts cut out; and frame 0's time."""
        rng = np.random.default_rng(self.config.seed)
        emulator = FobEmulator(TrajectorySource(self.trajectory, self.lab, rng))
        driver = FobDriver(InProcessSerial(emulator), FobConfig())
        driver.initialize()
        n = int(np.ceil(duration_s * emulator.measurement_rate_hz))
        readings = TrackerReadings.concat(driver.readings(n))
        driver.close()
        t, pos, quat = readings.t_host_s, readings.position_m, readings.quat_wxyz
        c = self.config
        t0 = t[0] + LEAD_IN_S + max(0.0, c.sim_latency_s)
        t = t + c.sim_latency_s  # the records' stamps arrive late by the true latency
        keep = np.ones(len(t), bool)
        for start, length in c.dropouts:
            keep &= ~((t >= t0 + start) & (t < t0 + start + length))
        return TrackerStream(t[keep], pos[keep], quat[keep], c.max_tracker_gap_s), t0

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

    def frames(self) -> Iterator[SourceFrame]:
        rng = np.random.default_rng(self.config.seed + 1)
        dropped = set(self.config.drop_frames)
        for i in range(self.config.n_frames):
            if i in dropped:
                continue  # the camera lost it: never delivered (the next frame comes late)
            t = self.t0_s + i / self.config.fps
            yield SourceFrame(Frame(i, t, self._image(t, rng)), self.true_cam2world(t))

    def reading_at(self, t_s: float) -> FrameReading:
        return self._records.reading_at(t_s)

    def tracker_records(self) -> TrackerStream:
        return self._records

    def faults(self) -> None:
        return None

    def quick_model(self, method: str) -> CorrectionModel:
        """A model of ``method`` fitted on the simulated lab around where the head goes (the
        tracker's records, grown by :data:`QUICK_MODEL_MARGIN_M`): what a simulated run uses for
        a model named without a file (:mod:`arreg.app.pipeline.sim_models`)."""
        from arreg.app.pipeline.sim_models import quick_model

        p = self._records.position_m
        centre, half = (p.min(0) + p.max(0)) / 2, (p.max(0) - p.min(0)) / 2 + QUICK_MODEL_MARGIN_M
        return quick_model(self.lab, method, centre, half, self._records.quat_wxyz, seed=self.config.seed)

    def close(self) -> None:
        self.sim_camera.renderer.release()
