"""A person collecting samples with the Faro arm: where, at what orientation, how still.

A session is deterministic given ``seed`` and — so an interrupted collection can resume —
sample ``k`` depends only on ``(seed, k)``: it draws everything (pose, motion, the FOB's and
the arm's noise) from its own generator ``np.random.default_rng([seed, k])``.

Per sample: a receiver pose inside the operator's range that the arm can reach, held
roughly level and turned freely in azimuth; the true poses at the times of the
``tracker_readings`` FOB readings (``1/measurement_rate`` apart) and the ``truth_readings``
Faro readings (spread over the same window at the arm's rate). Most samples are still
apart from hand tremor; a ``moving_fraction`` drift with a log-normal speed, which is what
the paper's noise metric is there to reject.

With an :class:`~arreg.tracking.sim.orientation_region.OrientationRegion` the operator holds
the receiver only at orientations inside it: the profile's orientations conditioned on the
region (rejection sampling from the sample's own generator, after its noise draws, so the
unrestricted sessions are unchanged), one orientation per sample tried at every candidate
position.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import ndtri  # inverse normal CDF: normals from the sample's uniforms

from arreg.calib import rotations as rot
from arreg.calib.readings_csv import Readings
from arreg.tracking.sim.orientation_profiles import ORIENTATION_PROFILES

_CANDIDATES = 48  # rejection-sampling tries per sample; P(all fail) < 1e-12 in the labs here
_PER_SAMPLE_DRAWS = _CANDIDATES * 6 + 16  # uniforms drawn per sample before the noise normals
# orientation tries per sample inside a region: a region holding 10 % of the profile's
# orientations fails one sample in 10**12 (the orientation split's hold 33 % and 41 %)
REGION_TRIES = 256


@dataclass
class Session:
    """True poses of S samples; T tracker and U truth readings each (receiver2transmitter)."""

    seed: int
    sample_id: np.ndarray  # (S,)
    moving: np.ndarray  # (S,) bool, the operator was moving the arm during this sample
    tracker_time_s: np.ndarray  # (S, T) from the sample's start
    tracker_position_m: np.ndarray  # (S, T, 3)
    tracker_quat_wxyz: np.ndarray  # (S, T, 4)
    truth_time_s: np.ndarray  # (S, U)
    truth_position_m: np.ndarray  # (S, U, 3)
    truth_quat_wxyz: np.ndarray  # (S, U, 4)
    tracker_normals: np.ndarray  # (S, T, 3, 3) the FOB's noise draws for these readings
    truth_normals: np.ndarray  # (S, U, 6) the arm's noise draws

    def __len__(self) -> int:
        return len(self.sample_id)


def human_orientations(uniforms: np.ndarray, cfg: dict) -> np.ndarray:
    """Receiver2transmitter quaternions (..., 4) from uniforms (..., 3): azimuth uniform, elevation
    and roll normal (``elevation_sigma_deg``, ``roll_sigma_deg``) clipped at ``max_tilt_deg``."""
    u = np.clip(uniforms, 1e-12, 1 - 1e-12)
    tilt = np.radians(cfg["max_tilt_deg"])
    az = (2.0 * u[..., 0] - 1.0) * np.pi
    el = np.clip(np.radians(cfg["elevation_sigma_deg"]) * ndtri(u[..., 1]), -tilt, tilt)
    ro = np.clip(np.radians(cfg["roll_sigma_deg"]) * ndtri(u[..., 2]), -tilt, tilt)
    return rot.quat_from_euler_zyx(az, el, ro)


def sample_orientations(uniforms: np.ndarray, cfg: dict, profile: str = "human") -> np.ndarray:
    """Receiver2transmitter quaternions (..., 4) from uniforms (..., 3) under an orientation profile.

    ``"human"`` is :func:`human_orientations` (the operator config ``cfg``); ``"hmd"`` restricts them
    to the head rig's views of the board (outside-looking-in, :mod:`arreg.tracking.sim.hmd_profile`, the
    rig of ``assets/fixtures/head_rig.toml``).
    """
    if profile == "human":
        return human_orientations(uniforms, cfg)
    if profile == "hmd":
        from arreg.tracking.sim.hmd_profile import HmdProfile
        return HmdProfile.from_rig().orientations(uniforms)
    raise ValueError(f"unknown orientation profile {profile!r}: expected one of {', '.join(ORIENTATION_PROFILES)}")


def region_orientations(uniforms: np.ndarray, cfg: dict, profile: str, region) -> np.ndarray:
    """Per sample the first of its tries (S, R, 3 uniforms) whose orientation lies in ``region``:
    quaternions (S, 4); ValueError when a sample has none (the region is too small)."""
    q = sample_orientations(uniforms, cfg, profile)
    inside = region.contains(q)
    if not np.all(inside.any(axis=1)):
        raise ValueError(f"orientation region {region} holds too few of the {profile!r} profile's orientations: "
                         f"no sample in {uniforms.shape[1]} tries")
    return q[np.arange(len(q)), np.argmax(inside, axis=1)]


def _candidates(lab, u: np.ndarray, cfg: dict, profile: str = "human",
                q: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Candidate receiver poses from uniforms (..., 6) and which of them the operator can take.

    The orientation is drawn as a person holds the rod (or given, ``q`` (..., 4)), the Faro
    tip uniformly in the arm's reach shell around its base; the receiver sits on the rod. A
    candidate is kept if it is within the operator's range from the ERT and clearly below it.
    """
    q = sample_orientations(u[..., 3:], cfg, profile) if q is None else np.broadcast_to(q, u.shape[:-1] + (4,))
    faro = lab.faro
    r0, r1 = faro.min_reach_m, faro.reach_m
    reach = (r0 ** 3 + u[..., 0] * (r1 ** 3 - r0 ** 3)) ** (1.0 / 3.0)
    z = 2.0 * u[..., 1] - 1.0
    phi = 2.0 * np.pi * u[..., 2]
    s = np.sqrt(1.0 - z * z)
    tip = reach[..., None] * np.stack([s * np.cos(phi), s * np.sin(phi), z], axis=-1)
    # receiver2transmitter = base2transmitter . tip2base . receiver2tip, with the tip's rotation
    # fixed by the receiver's: R_tip2base = R_base2transmitter^T R_r2t R_receiver2tip^T
    q_t2b = rot.quat_multiply(rot.quat_conjugate(faro.base2transmitter.quat_wxyz),
                              rot.quat_multiply(q, rot.quat_conjugate(faro.receiver2tip.quat_wxyz)))
    p = faro.base2transmitter.apply(tip + rot.rotate(q_t2b, faro.receiver2tip.position_m))
    r = np.linalg.norm(p, axis=-1)
    ok = (r >= cfg["min_range_m"]) & (r <= cfg["max_range_m"]) & (p[..., 2] > 0.2 * r)
    return p, q, ok


def _sample_uniforms(seed: int, ids: np.ndarray, n_tracker: int, n_truth: int, region_tries: int = 0):
    """Each sample's own draws: uniforms for pose and motion, FOB and arm noise normals, then
    ``region_tries`` orientation tries (S, R, 3)."""
    u = np.empty((len(ids), _PER_SAMPLE_DRAWS))
    zt = np.empty((len(ids), n_tracker, 3, 3))
    zf = np.empty((len(ids), n_truth, 6))
    ur = np.empty((len(ids), region_tries, 3))
    for i, k in enumerate(ids):
        g = np.random.default_rng([seed, int(k)])
        u[i] = g.random(_PER_SAMPLE_DRAWS)
        zt[i] = g.standard_normal((n_tracker, 3, 3))
        zf[i] = g.standard_normal((n_truth, 6))
        if region_tries:
            ur[i] = g.random((region_tries, 3))
    return u, zt, zf, ur


def generate_session(lab, n_samples: int, seed: int, first_sample: int = 0, profile: str = "human",
                     region=None) -> Session:
    """Samples ``first_sample .. first_sample + n_samples - 1`` of the session ``seed`` in ``lab``
    (receiver orientations from ``profile``, see :func:`sample_orientations`, restricted to the
    :class:`~arreg.tracking.sim.orientation_region.OrientationRegion` ``region`` if given)."""
    cfg = lab.config["operator"]
    ids = np.arange(first_sample, first_sample + n_samples)
    n_t, n_u = cfg["tracker_readings"], cfg["truth_readings"]
    u, z_tracker, z_truth, u_region = _sample_uniforms(seed, ids, n_t, n_u, REGION_TRIES if region else 0)
    s = len(ids)
    q_region = None if region is None else region_orientations(u_region, cfg, profile, region)[:, None]
    cand_p, cand_q, ok = _candidates(lab, u[:, :_CANDIDATES * 6].reshape(s, _CANDIDATES, 6), cfg, profile, q_region)
    if not np.all(ok.any(axis=1)):
        raise ValueError("operator range and arm reach do not overlap: no reachable sample poses")
    first = np.argmax(ok, axis=1)
    p0 = cand_p[np.arange(s), first]
    q0 = cand_q[np.arange(s), first]

    m = u[:, _CANDIDATES * 6:]
    moving = m[:, 0] < cfg["moving_fraction"]
    spread = cfg["moving_spread"]
    speed = cfg["moving_speed_median_m_s"] * np.exp(spread * ndtri(np.clip(m[:, 1], 1e-12, 1 - 1e-12)))
    ang_speed = np.radians(cfg["moving_angular_speed_median_deg_s"]) * np.exp(spread * ndtri(np.clip(m[:, 2], 1e-12, 1 - 1e-12)))
    direction = _unit_vectors(m[:, 3:5])
    axis = _unit_vectors(m[:, 5:7])
    velocity = np.where(moving[:, None], speed[:, None] * direction, 0.0)
    omega = np.where(moving[:, None], ang_speed[:, None] * axis, 0.0)
    phase = m[:, 7:13] * 2.0 * np.pi
    start = m[:, 13] / lab.measurement_rate_hz  # the arm's first reading is not synchronised with the FOB's

    t_tracker = np.broadcast_to(np.arange(n_t) / lab.measurement_rate_hz, (s, n_t))
    t_truth = start[:, None] + np.arange(n_u) / lab.faro.reading_rate_hz
    poses = [_pose_at(t, p0, q0, velocity, omega, phase, cfg) for t in (t_tracker, t_truth)]
    return Session(seed, ids, moving, np.array(t_tracker), poses[0][0], poses[0][1], t_truth,
                   poses[1][0], poses[1][1], z_tracker, z_truth)


def _unit_vectors(u2: np.ndarray) -> np.ndarray:
    """Uniform directions (S, 3) from pairs of uniforms (S, 2)."""
    z = 2.0 * u2[:, 0] - 1.0
    phi = 2.0 * np.pi * u2[:, 1]
    s = np.sqrt(1.0 - z * z)
    return np.stack([s * np.cos(phi), s * np.sin(phi), z], axis=1)


def _pose_at(t, p0, q0, velocity, omega, phase, cfg):
    """Poses (S, n, 3), (S, n, 4) at times t (S, n): drift plus sinusoidal tremor."""
    w = 2.0 * np.pi * cfg["tremor_hz"]
    tremor_p = cfg["tremor_amplitude_m"] * np.sin(w * t[..., None] + phase[:, None, :3])
    tremor_r = np.radians(cfg["tremor_angle_deg"]) * np.sin(w * t[..., None] + phase[:, None, 3:])
    pos = p0[:, None] + velocity[:, None] * t[..., None] + tremor_p
    turn = rot.quat_from_rotvec(omega[:, None] * t[..., None] + tremor_r)
    return pos, rot.quat_multiply(turn, q0[:, None])


def session_readings(lab, session: Session, quantize: bool = True) -> Readings:
    """The interchange rows of a session: per sample its tracker rows (the FOB through the lab),
    then its truth rows (the arm's readings resolved through the loop with the true transforms)."""
    s, n_t = session.tracker_position_m.shape[:2]
    n_u = session.truth_position_m.shape[1]
    t_pos, t_quat = lab.measure_from_normals(session.tracker_position_m.reshape(-1, 3),
                                             session.tracker_quat_wxyz.reshape(-1, 4),
                                             session.tracker_normals.reshape(-1, 3, 3), quantize)
    tip_p, tip_e = lab.faro.read_from_normals(session.truth_position_m.reshape(-1, 3),
                                              session.truth_quat_wxyz.reshape(-1, 4), session.truth_normals.reshape(-1, 6))
    g_pos, g_quat = lab.faro.tip2base_to_receiver2transmitter(tip_p, tip_e)
    pos = np.concatenate([t_pos.reshape(s, n_t, 3), g_pos.reshape(s, n_u, 3)], axis=1).reshape(-1, 3)
    quat = np.concatenate([t_quat.reshape(s, n_t, 4), g_quat.reshape(s, n_u, 4)], axis=1).reshape(-1, 4)
    source = np.tile(np.array(["tracker"] * n_t + ["truth"] * n_u), s)
    sample = np.repeat(session.sample_id, n_t + n_u)
    return Readings(sample, source, pos, quat)


def collect_readings(lab, n_samples: int, seed: int, first_sample: int = 0, chunk: int = 2048,
                     on_chunk=None, profile: str = "human", region=None) -> Readings:
    """Generate and measure a session in chunks (``on_chunk(done)`` after each, for a progress bar);
    ``profile`` picks the receiver orientations (:func:`sample_orientations`), ``region`` restricts
    them (:func:`generate_session`)."""
    parts = []
    for lo in range(first_sample, first_sample + n_samples, chunk):
        n = min(chunk, first_sample + n_samples - lo)
        parts.append(session_readings(lab, generate_session(lab, n, seed, lo, profile, region)))
        if on_chunk is not None:
            on_chunk(n)
    return Readings.concatenate(parts) if parts else Readings([], [], np.zeros((0, 3)), np.zeros((0, 4)))
