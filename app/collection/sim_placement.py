"""The simulated operator: for sample k, places the receiver where the session says.

The session (``arreg.tracking.sim.operator``) gives sample ``k``'s true poses and noise draws from
``(seed, k)`` alone. The operator measures the sample's FOB readings through the lab (in
batches of :data:`CHUNK` samples aligned on multiples of it, so a resumed run computes
exactly the same numbers) and queues them in :class:`QueuedPoseSource`, which the FOB
emulator reports record by record — the readings still reach the host as protocol bytes
through the driver — and hands the arm's true poses to the simulated Faro arm.
"""
from __future__ import annotations

from collections import deque
from dataclasses import asdict, dataclass, replace

import numpy as np

from arreg.calib import rotations as rot
from arreg.tracking.sim.operator import Session, generate_session
from arreg.tracking.truth import SimFaroTruth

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


@dataclass(frozen=True)
class OrientationPlan:
    """Paper §4.7: the receiver held at one position and turned through a grid of orientations.

    Sample ``k`` is the ``k``-th (azimuth, elevation, roll) of
    :func:`arreg.app.studies.orientation_dependence.orientation_grid` (azimuth -180..180 by ``az_step_deg``,
    elevation ±60 by ``el_step_deg``, each roll), at ``position_m`` in the transmitter frame
    (None: the centre of the lab's ``[volume]``, fixed when the session opens). With ``region``
    (``[!]CENTER:RADIUS_DEG``, :class:`~arreg.tracking.sim.orientation_region.OrientationRegion`)
    the grid keeps, in its order, only the orientations inside it: the operator is asked for no
    other.
    """

    position_m: tuple[float, float, float] | None = None
    az_step_deg: float = 20.0
    el_step_deg: float = 20.0
    rolls_deg: tuple[float, ...] = (0.0,)
    region: str | None = None

    def angles_deg(self) -> np.ndarray:
        """(K, 3) azimuth, elevation, roll in degrees, sample order."""
        from arreg.app.studies.orientation_dependence import orientation_grid

        angles = orientation_grid(self.az_step_deg, self.el_step_deg, rolls_deg=self.rolls_deg)
        if self.region is None:
            return angles
        from arreg.tracking.sim.orientation_region import OrientationRegion

        a = np.radians(angles)
        return angles[OrientationRegion.parse(self.region).contains(rot.quat_from_euler_zyx(a[:, 0], a[:, 1], a[:, 2]))]

    def __len__(self) -> int:
        return len(self.angles_deg())

    def at(self, lab) -> "OrientationPlan":
        """This plan with its position resolved in ``lab``."""
        if self.position_m is not None:
            return self
        lo, hi = (np.asarray(lab.config["volume"][k], float) for k in ("min_m", "max_m"))
        return replace(self, position_m=tuple(float(v) for v in (lo + hi) / 2))

    def as_meta(self) -> dict:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(self).items()}

    @classmethod
    def from_meta(cls, d: dict) -> "OrientationPlan":
        pos = d.get("position_m")
        return cls(None if pos is None else tuple(map(float, pos)), float(d["az_step_deg"]), float(d["el_step_deg"]),
                   tuple(map(float, d["rolls_deg"])), d.get("region"))


def still_sessions(lab, plan: OrientationPlan, n_samples: int, seed: int, first_sample: int) -> list[Session]:
    """Samples ``first_sample ..+n_samples`` of a §4.7 plan, held still, except those the arm cannot reach.

    Each sample's FOB and arm noise comes from ``default_rng([seed, k])`` alone, as in the
    operator's sessions, so a resumed run measures the same numbers.
    """
    cfg = lab.config["operator"]
    n_t, n_u = cfg["tracker_readings"], cfg["truth_readings"]
    ids = np.arange(first_sample, min(first_sample + n_samples, len(plan)))
    a = np.radians(plan.angles_deg()[ids])
    quat = rot.quat_from_euler_zyx(a[:, 0], a[:, 1], a[:, 2])
    pos = np.tile(np.asarray(plan.position_m, float), (len(ids), 1))
    faro = lab.faro
    tip, _ = faro.receiver2transmitter_to_tip2base(pos, quat)
    reach = np.linalg.norm(tip, axis=1)
    ok = (reach >= faro.min_reach_m) & (reach <= faro.reach_m)
    ids, pos, quat = ids[ok], pos[ok], quat[ok]
    if not len(ids):
        return []
    draws = [np.random.default_rng([seed, int(k)]) for k in ids]
    z_t = np.array([g.standard_normal((n_t, 3, 3)) for g in draws])
    z_u = np.array([g.standard_normal((n_u, 6)) for g in draws])
    s = len(ids)
    return [Session(seed, ids, np.zeros(s, bool),
                    np.broadcast_to(np.arange(n_t) / lab.measurement_rate_hz, (s, n_t)),
                    np.repeat(pos[:, None], n_t, axis=1), np.repeat(quat[:, None], n_t, axis=1),
                    np.broadcast_to(np.arange(n_u) / faro.reading_rate_hz, (s, n_u)),
                    np.repeat(pos[:, None], n_u, axis=1), np.repeat(quat[:, None], n_u, axis=1), z_t, z_u)]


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
    """Drives the in-process FOB emulator's :class:`QueuedPoseSource` and a :class:`SimFaroTruth`.

    With ``plan`` the operator holds the receiver still at the plan's poses (paper §4.7)
    instead of collecting the lab's random session.
    """

    def __init__(self, lab, seed: int, n_tracker: int, n_truth: int, source: QueuedPoseSource,
                 truth: SimFaroTruth, total_samples: int, plan: OrientationPlan | None = None):
        cfg = dict(lab.config)
        cfg["operator"] = {**cfg["operator"], "tracker_readings": n_tracker, "truth_readings": n_truth}
        self.lab = replace(lab, config=cfg)
        self.seed, self.source, self.truth, self.total = int(seed), source, truth, int(total_samples)
        self.plan = plan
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
        sessions = (still_sessions(self.lab, self.plan, n, self.seed, lo) if self.plan is not None
                    else reachable_sessions(self.lab, n, self.seed, lo))
        by_id = {int(i): entry for session in sessions
                 for i, entry in zip(session.sample_id, self._measure(session))}
        self._lo, self._chunk = lo, [by_id.get(j) for j in range(lo, lo + n)]

    def order(self, todo: list[int]) -> list[int]:
        return todo  # any sample, any time: ascending keeps a chunk's batched measurement in use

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
    from arreg.calib.point_registration import square_corners
    from arreg.calib.transforms import invert_transform, transform_points

    corners = square_corners(side_m, center_m=(side_m / 2 + 0.1, side_m / 2 + 0.1, 0.0))
    faro = lab.faro
    frame2base = invert_transform(faro.base2transmitter.as_matrix()) @ faro.frame2transmitter.as_matrix()
    touched = transform_points(frame2base, corners) + faro.position_sigma_m * rng.standard_normal((4, 3))
    at_tx = transform_points(faro.frame2transmitter.as_matrix(), corners)
    upper = replace(lab, hemisphere="upper")
    quat = np.tile(faro.frame2transmitter.quat_wxyz, (4 * fob_readings, 1))
    pos, _ = upper.measure(np.repeat(at_tx, fob_readings, axis=0), quat, rng)
    return corners, touched, pos.reshape(4, fob_readings, 3).mean(axis=1)
