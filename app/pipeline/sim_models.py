"""A quick correction model for the simulated lab when the caller has none.

``arreg run --sim`` without ``--model`` should still show what a LUT does, without the
demo's full 12801-sample collection: sample the lab directly (11 tracker readings per
pose, exact truth, random orientations) in a box around the head region and fit any
registered method through :func:`calib.correction.build_model` (same noise cut-offs).
The full collection through the FOB protocol and the Faro arm is ``make demo``'s job.
"""
from __future__ import annotations

import numpy as np

from calib import rotations as rot
from calib.correction import build_model
from calib.correction.base import CorrectionModel
from calib.readings_csv import Readings
from calib.samples import summarize_samples

READINGS_PER_SAMPLE = 11


def quick_model(lab, method: str, centre_m, half_size_m, n_samples: int = 1500, seed: int = 0,
                max_tilt_deg: float = 60.0, **params) -> CorrectionModel:
    """Fit ``method`` on ``n_samples`` poses uniform in the box ``centre +- half_size`` (m,
    transmitter frame) with orientations within ``max_tilt_deg`` of identity (a head's range)."""
    rng = np.random.default_rng(seed)
    centre, half = np.asarray(centre_m, float), np.asarray(half_size_m, float)
    pos = centre + rng.uniform(-1, 1, (n_samples, 3)) * half
    quat = rot.quat_from_rotvec(rng.uniform(-1, 1, (n_samples, 3)) * np.radians(max_tilt_deg) / np.sqrt(3))
    rep_p, rep_q = np.repeat(pos, READINGS_PER_SAMPLE, 0), np.repeat(quat, READINGS_PER_SAMPLE, 0)
    meas_p, meas_q = lab.measure(rep_p, rep_q, rng)
    ids = np.arange(n_samples)
    readings = Readings(np.concatenate([np.repeat(ids, READINGS_PER_SAMPLE), ids]),
                        np.array(["tracker"] * len(meas_p) + ["truth"] * n_samples),
                        np.concatenate([meas_p, pos]), np.concatenate([meas_q, quat]))
    provenance = {"lab": getattr(lab, "name", "?"), "seed": seed, "source": "app.pipeline.sim_models.quick_model"}
    return build_model(method, summarize_samples(readings), provenance=provenance, **params)
