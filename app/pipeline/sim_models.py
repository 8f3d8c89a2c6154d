"""A quick correction model for the simulated lab when the caller has none.

``arreg run --sim`` without ``--model`` should still show what a LUT does, without the
demo's full 12801-sample collection: sample the lab directly (11 tracker readings per
pose, exact truth, random orientations) in a box around the head region and fit any
registered method through :func:`arreg.calib.correction.build_model` (same noise cut-offs).
The full collection through the FOB protocol and the Faro arm is ``make demo``'s job.
"""
from __future__ import annotations

import numpy as np

from arreg.calib import rotations as rot
from arreg.calib.correction import build_model
from arreg.calib.correction.base import CorrectionModel
from arreg.calib.readings_csv import Readings
from arreg.calib.samples import summarize_samples

READINGS_PER_SAMPLE = 11


def quick_model(lab, method: str, centre_m, half_size_m, ref_quat_wxyz=None, n_samples: int = 3000,
                seed: int = 0, spread_deg: float = 20.0, **params) -> CorrectionModel:
    """Fit ``method`` on ``n_samples`` poses uniform in the box ``centre +- half_size`` (m,
    transmitter frame); orientations are reference orientations (M, 4) (default identity)
    turned by up to ``spread_deg`` about a random axis: the range a head covers, since the
    tracker's orientation error depends on orientation as well as position."""
    rng = np.random.default_rng(seed)
    centre, half = np.asarray(centre_m, float), np.asarray(half_size_m, float)
    pos = centre + rng.uniform(-1, 1, (n_samples, 3)) * half
    ref = rot.IDENTITY_WXYZ[None] if ref_quat_wxyz is None else np.asarray(ref_quat_wxyz, float).reshape(-1, 4)
    axis = rng.normal(size=(n_samples, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    turn = rot.quat_from_rotvec(axis * np.radians(spread_deg) * rng.uniform(0, 1, (n_samples, 1)))
    quat = rot.quat_multiply(turn, ref[rng.integers(0, len(ref), n_samples)])
    rep_p, rep_q = np.repeat(pos, READINGS_PER_SAMPLE, 0), np.repeat(quat, READINGS_PER_SAMPLE, 0)
    meas_p, meas_q = lab.measure(rep_p, rep_q, rng)
    ids = np.arange(n_samples)
    readings = Readings(np.concatenate([np.repeat(ids, READINGS_PER_SAMPLE), ids]),
                        np.array(["tracker"] * len(meas_p) + ["truth"] * n_samples),
                        np.concatenate([meas_p, pos]), np.concatenate([meas_q, quat]))
    provenance = {"lab": getattr(lab, "name", "?"), "seed": seed, "source": "arreg.app.pipeline.sim_models.quick_model"}
    return build_model(method, summarize_samples(readings), provenance=provenance, **params)
