"""The simulated operator: for sample k, places the receiver where the session says.

The session (``tracking.sim.operator``) gives sample ``k``'s true poses and noise draws from
``(seed, k)`` alone. The operator measures the sample's FOB readings through the lab (in
batches of :data:`CHUNK` samples aligned on multiples of it, so a resumed run computes
exactly the same numbers) and queues them in :class:`QueuedPoseSource`, which the FOB
emulator reports record by record — the readings still reach the host as protocol bytes
through the driver — and hands the arm's true poses to the simulated Faro arm.
"""
from __future__ import annotations

from collections import deque
from dataclasses import replace

import numpy as np

from tracking.sim.operator import generate_session
from tracking.truth import SimFaroTruth

CHUNK = 256


def reachable_sessions(lab, n_samples: int, seed: int, first_sample: int) -> list:
    """Sessions covering samples ``first_sample ..+n_samples`` except those nobody can reach.

    ``generate_session`` refuses a whole batch when one sample finds no reachable pose; then
    the batch is generated one sample at a time and the unreachable samples are left out
    (they stay unreachable on every run: sample k depends only on (seed, k)).
    """
    try:
        return [generate_session(lab, n_samples, seed, first_sample)]
    except ValueError:
        pass
    out = []
    for k in range(first_sample, first_sample + n_samples):
        try:
            out.append(generate_session(lab, 1, seed, k))
        except ValueError:
            continue
    return out


class QueuedPoseSource:
    """An emulator pose source that reports pre-measured poses in order (one bird).

    Measuring a whole chunk in one batched call is what makes a 12801-sample collection take
    minutes; each record the emulator sends is still one queued measurement. An empty queue
    repeats the last pose (a driver's extra POINT, e.g. during start-up).
    """

    def __init__(self, measurement_rate_hz: float):
        self.measurement_rate_hz = float(measurement_rate_hz)
        self._queue: deque[tuple[np.ndarray, np.ndarray]] = deque()
        self._last = (np.array([0.0, 0.0, 0.5]), np.array([1.0, 0.0, 0.0, 0.0]))

    def load(self, position_m: np.ndarray, quat_wxyz: np.ndarray) -> None:
        """Replace the queue with these measured poses (n, 3), (n, 4)."""
        self._queue = deque(zip(np.asarray(position_m, float), np.asarray(quat_wxyz, float)))

    def poses_at(self, t_s: float, birds) -> list[tuple[np.ndarray, np.ndarray]]:
        if self._queue:
            self._last = self._queue.popleft()
        return [self._last for _ in birds]


class SimOperator:
    """Drives the in-process FOB emulator's :class:`QueuedPoseSource` and a :class:`SimFaroTruth`."""

    def __init__(self, lab, seed: int, n_tracker: int, n_truth: int, source: QueuedPoseSource,
                 truth: SimFaroTruth, total_samples: int):
        cfg = dict(lab.config)
        cfg["operator"] = {**cfg["operator"], "tracker_readings": n_tracker, "truth_readings": n_truth}
        self.lab = replace(lab, config=cfg)
        self.seed, self.source, self.truth, self.total = int(seed), source, truth, int(total_samples)
        self._lo = 0
        self._chunk: list[tuple | None] = []

    def _measure(self, session) -> list[tuple]:
        """Per sample of ``session``: (measured FOB pos, quat, true arm pos, quat, arm normals)."""
        s, t = session.tracker_position_m.shape[:2]
        pos, quat = self.lab.measure_from_normals(session.tracker_position_m.reshape(-1, 3),
                                                  session.tracker_quat_wxyz.reshape(-1, 4),
                                                  session.tracker_normals.reshape(-1, 3, 3), quantize=False)
        pos, quat = pos.reshape(s, t, 3), quat.reshape(s, t, 4)
        return [(pos[i], quat[i], session.truth_position_m[i], session.truth_quat_wxyz[i], session.truth_normals[i])
                for i in range(s)]

    def _load_chunk(self, k: int) -> None:
        lo = (k // CHUNK) * CHUNK
        n = min(CHUNK, max(self.total, k + 1) - lo)
        by_id = {int(i): entry for session in reachable_sessions(self.lab, n, self.seed, lo)
                 for i, entry in zip(session.sample_id, self._measure(session))}
        self._lo, self._chunk = lo, [by_id.get(j) for j in range(lo, lo + n)]

    def prepare(self, k: int) -> bool:
        """Put the receiver at sample k: queue its FOB measurements, hold its arm poses.

        Returns False when the simulated person cannot reach any pose for this sample.
        """
        if not self._lo <= k < self._lo + len(self._chunk):
            self._load_chunk(k)
        entry = self._chunk[k - self._lo]
        if entry is None:
            return False
        fob_p, fob_q, arm_p, arm_q, arm_z = entry
        self.source.load(fob_p, fob_q)
        self.truth.hold(arm_p, arm_q, arm_z)
        return True


def touch_square(lab, side_m: float, rng: np.random.Generator, fob_readings: int = 11
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The paper's Frame calibrations, simulated: a square of side ``side_m`` on the Frame's underside.

    Returns the corners (4, 3) in the Frame, the Faro tip touching them (4, 3) in the Faro
    base frame (with the arm's noise), and the FOB receiver centred on them (4, 3) in the
    transmitter frame (mean of ``fob_readings`` distorted readings each). The Frame is above
    the ERT, so the FOB is read in the upper hemisphere there.
    """
    from calib.point_registration import square_corners
    from calib.transforms import invert_transform, transform_points

    corners = square_corners(side_m, center_m=(side_m / 2 + 0.1, side_m / 2 + 0.1, 0.0))
    faro = lab.faro
    frame2base = invert_transform(faro.base2transmitter.as_matrix()) @ faro.frame2transmitter.as_matrix()
    touched = transform_points(frame2base, corners) + faro.position_sigma_m * rng.standard_normal((4, 3))
    at_tx = transform_points(faro.frame2transmitter.as_matrix(), corners)
    upper = replace(lab, hemisphere="upper")
    quat = np.tile(faro.frame2transmitter.quat_wxyz, (4 * fob_readings, 1))
    pos, _ = upper.measure(np.repeat(at_tx, fob_readings, axis=0), quat, rng)
    return corners, touched, pos.reshape(4, fob_readings, 3).mean(axis=1)
