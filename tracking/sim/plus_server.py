"""A PlusServer stand-in: an EM sensor and an optical marker on one body, over OpenIGTLink.

The lab of the optical workflow (issue 13): an EM sensor and an optical marker are mounted on
one rigid body that a person carries between stations (:class:`arreg.tracking.sim.freehand.
FreehandPath`); PlusServer streams both as TRANSFORM messages on loopback:

* ``EMSensorToTracker``: the simulated lab's reading of the receiver (:meth:`Lab.measure`,
  distorted, noisy; ``receiver2transmitter``), millimetres;
* ``MarkerToTracker``: the true pose through the fixed ``marker2receiver`` and
  ``tracker2transmitter``, ``marker2tracker = transmitter2tracker · receiver2transmitter ·
  marker2receiver``, with the optical tracker's noise (0.25 mm RMS, 0.1 deg RMS by default),
  millimetres.

Each stream has its own rate (40-100 Hz) with jitter; a message's header timestamp is the
instant of its measurement (seconds since 1970) on that device's clock, and the clock of one
stream may be ``offset_s`` late, the offset :mod:`arreg.calib.clock_offset` recovers.

The server (:class:`~arreg.tracking.igtl.server.IgtlServer`) accepts any number of clients and
sends every client every message (as PlusServer does); the message bytes are :mod:`pyigtl`'s
(an independent packer, so arreg's reader is not tested against arreg's own packing).
It listens on 127.0.0.1 only (OpenIGTLink has no authentication).
"""
from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field

import numpy as np

from arreg.calib import rotations as rot
from arreg.calib.transforms import Pose, invert_transform, transform_from_pq
from arreg.tracking.igtl.server import IgtlServer
from arreg.tracking.sim.freehand import FreehandPath

EM_DEVICE = "EMSensorToTracker"
OPTICAL_DEVICE = "MarkerToTracker"
CHUNK_S = 0.25  # poses are computed this far ahead, in one batch per stream
CLIENT_QUEUE = 2000  # messages a slow client may lag before its oldest are dropped


def default_marker2receiver() -> Pose:
    """The marker's frame in the receiver's: 90 mm off the sensor, turned on its mount."""
    return Pose([0.035, -0.060, 0.055], rot.quat_from_euler_zyx(*np.radians([25.0, -12.0, 95.0])), "marker", "receiver")


def default_tracker2transmitter() -> Pose:
    """The optical tracker's frame in the transmitter's: 2 m to the side, looking at the volume."""
    return Pose([1.9, 0.4, 0.5], rot.quat_from_euler_zyx(*np.radians([170.0, 15.0, -80.0])), "tracker", "transmitter")


@dataclass
class StandInConfig:
    """What the stand-in streams (SI units; the wire carries millimetres)."""

    seed: int = 0
    em_rate_hz: float = 80.0
    optical_rate_hz: float = 60.0
    jitter: float = 0.2  # each period uniform in (1 ± jitter) / rate
    offset_s: float = 0.0  # how late the offset stream's clock stamps a measurement
    offset_device: str = OPTICAL_DEVICE
    optical_sigma_m: float = 0.00025  # RMS of the 3D position noise
    optical_sigma_rad: float = float(np.radians(0.1))  # RMS of the 3D rotation noise
    dwell_s: float = 0.6
    move_s: tuple[float, float] = (0.4, 0.9)
    volume: tuple | None = None  # (min, max) corners of the stations, m; default the lab's [volume]
    marker2receiver: Pose = field(default_factory=default_marker2receiver)
    tracker2transmitter: Pose = field(default_factory=default_tracker2transmitter)

    def __post_init__(self) -> None:
        for name in ("em_rate_hz", "optical_rate_hz"):
            if not 0 < getattr(self, name) <= 1000:
                raise ValueError(f"{name} must be in (0, 1000] Hz, got {getattr(self, name)}")
        if not 0 <= self.jitter < 1:
            raise ValueError(f"jitter must be in [0, 1), got {self.jitter}")
        if self.offset_device not in (EM_DEVICE, OPTICAL_DEVICE):
            raise ValueError(f"offset_device must be {EM_DEVICE} or {OPTICAL_DEVICE}")


class LabStreams:
    """The two streams' messages, chunk by chunk, in trajectory time (seconds from the start)."""

    def __init__(self, lab, config: StandInConfig, stations: int = 5000):
        self.lab = lab
        self.config = config
        self.path = FreehandPath.generate(lab, config.seed, stations, config.dwell_s, config.move_s, config.volume)
        self._rng = np.random.default_rng([config.seed, 0x1617])
        self._next = {EM_DEVICE: 0.0, OPTICAL_DEVICE: 0.0}
        self._marker2receiver = config.marker2receiver.as_matrix()
        self._transmitter2tracker = invert_transform(config.tracker2transmitter.as_matrix())

    def _times(self, device: str, rate_hz: float, until_s: float) -> np.ndarray:
        out, t = [], self._next[device]
        j = self.config.jitter
        while t < until_s:
            out.append(t)
            t += self._rng.uniform(1 - j, 1 + j) / rate_hz
        self._next[device] = t
        return np.array(out)

    def chunk(self, until_s: float) -> list[tuple[float, str, np.ndarray]]:
        """Every measurement up to ``until_s`` not yet given: ``(t_s, device, device2tracker
        4x4 in metres)`` in time order."""
        events = []
        t_em = self._times(EM_DEVICE, self.config.em_rate_hz, until_s)
        if len(t_em):
            p, q = self.path.pose_at(t_em)
            mp, mq = self.lab.measure(p, q, self._rng, quantize=False, t_s=t_em)
            events += [(t, EM_DEVICE, m) for t, m in zip(t_em, transform_from_pq(mp, mq))]
        t_opt = self._times(OPTICAL_DEVICE, self.config.optical_rate_hz, until_s)
        if len(t_opt):
            p, q = self.path.pose_at(t_opt)
            marker2tracker = self._transmitter2tracker @ transform_from_pq(p, q) @ self._marker2receiver
            n = len(t_opt)
            dp = self.config.optical_sigma_m / np.sqrt(3) * self._rng.standard_normal((n, 3))
            dr = self.config.optical_sigma_rad / np.sqrt(3) * self._rng.standard_normal((n, 3))
            turn = transform_from_pq(np.zeros((n, 3)), rot.quat_from_rotvec(dr))
            marker2tracker = marker2tracker @ turn  # rotation noise about the marker's origin
            marker2tracker[:, :3, 3] += dp
            events += [(t, OPTICAL_DEVICE, m) for t, m in zip(t_opt, marker2tracker)]
        events.sort(key=lambda e: e[0])
        return events


@dataclass
class ServeSummary:
    messages: dict  # device -> messages sent
    duration_s: float
    port: int


class PlusStandIn:
    """Serve :class:`LabStreams` on ``127.0.0.1:port`` (0: any free port) until :meth:`stop`.

    ``start()`` returns at once; the streams begin when the first client connects (so a client
    sees the session from its start) unless ``wait_for_client`` is False.
    """

    def __init__(self, lab, config: StandInConfig = StandInConfig(), port: int = 18944,
                 wait_for_client: bool = True):
        self.streams = LabStreams(lab, config)
        self.config = config
        self._server = IgtlServer("127.0.0.1", port, queue_messages=CLIENT_QUEUE)
        self.port = self._server.port
        self._stop = threading.Event()
        self._wait = wait_for_client
        self._threads: list[threading.Thread] = []
        self.sent = {EM_DEVICE: 0, OPTICAL_DEVICE: 0}
        self.started_unix_s: float | None = None

    def url(self, device: str) -> str:
        return f"igtl://127.0.0.1:{self.port}/{device}"

    def start(self) -> "PlusStandIn":
        thread = threading.Thread(target=self._stream, name="plus stand-in", daemon=True)
        thread.start()
        self._threads.append(thread)
        return self

    def _stream(self) -> None:
        import pyigtl  # the message bytes

        stop = self._stop
        while self._wait and not stop.is_set():
            if self._server.wait_for_clients(1, timeout_s=0.05):
                break
        t0_unix, t0_mono = time.time(), time.monotonic()
        self.started_unix_s = t0_unix
        ahead = 0.0
        while not stop.is_set() and ahead < self.streams.path.duration_s:
            ahead += CHUNK_S
            for t, device, matrix in self.streams.chunk(ahead):
                delay = t0_mono + t - time.monotonic()
                if delay > 0 and stop.wait(delay):
                    return
                mm = matrix.copy()
                mm[:3, 3] *= 1000.0
                stamp = t0_unix + t + (self.config.offset_s if device == self.config.offset_device else 0.0)
                self._server.send(pyigtl.TransformMessage(mm, timestamp=stamp, device_name=device).pack())
                self.sent[device] += 1

    def stop(self) -> ServeSummary:
        """Stop serving (idempotent) and say what was sent."""
        self._stop.set()
        self._server.close()
        for thread in self._threads:
            thread.join(timeout=2.0)
        elapsed = 0.0 if self.started_unix_s is None else time.time() - self.started_unix_s
        return ServeSummary(dict(self.sent), elapsed, self.port)

    def __enter__(self) -> "PlusStandIn":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()



def serve_plus(stop: threading.Event, lab: str = "unc-lab", port: int = 18944, config: StandInConfig = StandInConfig(),
               on_ready=None) -> ServeSummary:
    """Serve the stand-in for the lab ``lab`` (a name or TOML) until ``stop`` is set;
    ``on_ready(server)`` once it listens."""
    from arreg.tracking.resources import lab_path
    from arreg.tracking.sim.lab import Lab

    server = PlusStandIn(Lab.from_toml(lab_path(lab)), config, port)
    try:
        server.start()
        if on_ready is not None:
            on_ready(server)
        stop.wait()
    finally:
        summary = server.stop()
    return summary
