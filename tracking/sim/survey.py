"""How wrong a lab's tracker is: the error statistics the paper reports, by region and distance.

* errors of single readings at random poses in the lab's survey region (the calibrated volume
  for the UNC lab, a shell < 1 m for outdoors) against the paper's numbers;
* position error and the §3.2 noise metrics of still 11-reading samples by distance;
* the §4.7 experiment: at one fixed position, orientation error over receiver azimuth × elevation;
* optionally a collection session as the operator takes it (11 + 3 readings per sample, the
  noise cut-offs applied, readings averaged): the paper's training-set numbers.
"""
from __future__ import annotations

import numpy as np

from arreg.calib import rotations as rot
from arreg.calib.metrics import orientation_noise, position_noise_m
from arreg.calib.samples import MAX_NOISE_ORI, MAX_NOISE_POS_M, summarize_samples
from arreg.tracking.sim.operator import collect_readings, human_orientations

DISTANCE_BINS_M = (0.2, 0.5, 0.8, 1.1, 1.4, 1.7, 2.0)
NOISE_POSES_PER_BIN = 60
# The shell excludes the band near the hemisphere's equator, where the device flips sides.
SHELL_MIN_DEPRESSION_DEG = 15.0


def survey_positions(lab, n: int, rng: np.random.Generator) -> np.ndarray:
    """Positions (n, 3) uniform in the lab's survey region (box ``[volume]`` or range shell below the ERT)."""
    cfg = lab.config["survey"]
    if cfg["region"] == "volume":
        lo, hi = lab.config["volume"]["min_m"], lab.config["volume"]["max_m"]
        return lo + rng.random((n, 3)) * (hi - lo)
    return survey_positions_in_shell(cfg["min_range_m"], cfg["max_range_m"], n, rng)


def pose_errors(lab, position_m, quat_wxyz, rng) -> tuple[np.ndarray, np.ndarray]:
    """Position (m) and orientation (deg) errors of one FOB reading at each true pose."""
    mp, mq = lab.measure(position_m, quat_wxyz, rng)
    return np.linalg.norm(mp - position_m, axis=1), rot.angle_between_deg(mq, quat_wxyz)


def orientation_sweep(lab, position_m, azimuths_deg, elevations_deg, roll_deg: float = 0.0,
                      rng: np.random.Generator | None = None) -> np.ndarray:
    """Orientation error (deg), shape (n_elevations, n_azimuths), at one fixed position.

    Noise-free unless ``rng`` is given, so the table shows the deterministic error function.
    """
    az, el = np.meshgrid(np.radians(azimuths_deg), np.radians(elevations_deg))
    q = rot.quat_from_euler_zyx(az.ravel(), el.ravel(), np.full(az.size, np.radians(roll_deg)))
    p = np.broadcast_to(np.asarray(position_m, float), (az.size, 3))
    if rng is None:
        mp, mq = lab.measure_from_normals(p, q, None)
    else:
        mp, mq = lab.measure(p, q, rng)
    return rot.angle_between_deg(mq, q).reshape(az.shape)


def _stats(pos_err_m: np.ndarray, ori_err_deg: np.ndarray) -> dict:
    return {"n": int(len(pos_err_m)),
            "mean_position_mm": float(1e3 * pos_err_m.mean()), "max_position_mm": float(1e3 * pos_err_m.max()),
            "mean_orientation_deg": float(ori_err_deg.mean()), "max_orientation_deg": float(ori_err_deg.max())}


def session_stats(lab, n_samples: int, seed: int) -> dict:
    """Errors of a session's quiet, averaged samples (tracker vs truth through the loop) and its rejections."""
    samples = summarize_samples(collect_readings(lab, n_samples, seed))
    quiet = samples.quiet_mask()
    kept = samples.subset(quiet)
    pe = np.linalg.norm(kept.tracker_position_m - kept.truth_position_m, axis=1)
    oe = rot.angle_between_deg(kept.tracker_quat_wxyz, kept.truth_quat_wxyz)
    return {**_stats(pe, oe), "samples": int(n_samples), "rejected": int((~quiet).sum())}


def run_survey(lab, n_poses: int = 720, seed: int = 0, session_samples: int = 0) -> dict:
    """All survey figures as a JSON-ready dict (see the module docstring)."""
    rng = np.random.default_rng(seed)
    p = survey_positions(lab, n_poses, rng)
    q = human_orientations(rng.random((n_poses, 3)), lab.config["operator"])
    pe, oe = pose_errors(lab, p, q, rng)
    result = {"lab": lab.name, "receiver_serial": lab.receiver_serial, "seed": seed,
              "region": lab.config["survey"]["region"], "ours": _stats(pe, oe),
              "paper": dict(lab.config["survey"]["paper"])}
    # by distance: a fresh shell in each bin so every bin is populated
    n_tracker = lab.config["operator"]["tracker_readings"]
    rows = []
    for lo, hi in zip(DISTANCE_BINS_M[:-1], DISTANCE_BINS_M[1:]):
        n = NOISE_POSES_PER_BIN
        d = survey_positions_in_shell(lo, hi, n, rng)
        dq = human_orientations(rng.random((n, 3)), lab.config["operator"])
        bpe, boe = pose_errors(lab, d, dq, rng)
        mp, mq = lab.measure(np.repeat(d, n_tracker, 0), np.repeat(dq, n_tracker, 0), rng)
        npos = position_noise_m(mp.reshape(n, n_tracker, 3))
        nori = orientation_noise(mq.reshape(n, n_tracker, 4))
        rows.append({"range_m": [lo, hi], **_stats(bpe, boe),
                     "median_noise_position_mm": float(1e3 * np.median(npos)),
                     "p90_noise_position_mm": float(1e3 * np.percentile(npos, 90)),
                     "median_noise_orientation": float(np.median(nori)),
                     "over_cutoff_fraction": float(np.mean((npos > MAX_NOISE_POS_M) | (nori > MAX_NOISE_ORI)))})
    result["by_distance"] = rows
    azimuths = np.arange(-180.0, 180.0, 45.0)
    elevations = np.arange(-60.0, 61.0, 30.0)
    pos = lab.config["survey"]["sweep_position_m"]
    grid = orientation_sweep(lab, pos, azimuths, elevations)
    result["orientation_sweep"] = {"position_m": list(map(float, pos)), "azimuths_deg": azimuths.tolist(),
                                   "elevations_deg": elevations.tolist(), "error_deg": grid.round(3).tolist(),
                                   "range_deg": float(grid.max() - grid.min())}
    if session_samples:
        paper = lab.config["survey"]["paper_session"]
        result["session"] = {"ours": session_stats(lab, session_samples, seed),
                             "paper": None if paper is None else dict(paper)}
    return result


def survey_positions_in_shell(r0: float, r1: float, n: int, rng: np.random.Generator) -> np.ndarray:
    """Positions (n, 3) uniform in volume in a shell r0..r1 below the ERT (depression >= 15 deg)."""
    # uniform direction in the spherical cap z >= zmin (uniform z is uniform area on a sphere)
    zmin = np.sin(np.radians(SHELL_MIN_DEPRESSION_DEG))
    z = zmin + rng.random(n) * (1.0 - zmin)
    phi = rng.random(n) * 2.0 * np.pi
    s = np.sqrt(1.0 - z * z)
    r = (r0 ** 3 + rng.random(n) * (r1 ** 3 - r0 ** 3)) ** (1.0 / 3.0)
    return r[:, None] * np.stack([s * np.cos(phi), s * np.sin(phi), z], axis=1)
