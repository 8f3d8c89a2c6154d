"""Tables from restricted orientations (paper §6): the outside-looking-in trade-off.

Every correction method is built twice on the simulated lab — from a collection with the
operator's ``human`` orientations and from one restricted to the head rig's ``hmd`` views of
the board (:mod:`arreg.tracking.sim.hmd_profile`) — and each model is scored on independent test
samples of both profiles. The paper predicts the restricted table is better at the
orientations it was built for and worse elsewhere.

Besides the mean errors, each row gives the *receiver-frame orientation bias*: the angle of
the mean orientation error over the test samples. Only the tracker sees the receiver's axes,
so that part of its error goes whole into a head-to-camera calibration's rotation (the floor
``arreg calibrate head-camera`` prints). What the trade-off measured on unc-lab is in
``benchmarks/RESULTS.md`` (restricted orientations).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from arreg.app.studies.orientation_dependence import score
from arreg.calib.correction import build_model
from arreg.calib.metrics import orientation_bias_deg  # the head-camera floor, as calibrate reports it
from arreg.calib.samples import SampleSet, summarize_samples
from arreg.tracking.sim.operator import ORIENTATION_PROFILES, collect_readings

DEFAULT_METHODS = ("lut", "orientation-poly", "orientation-lut")


def profile_samples(lab, n: int, seed: int, profile: str) -> SampleSet:
    """``n`` samples of the operator session ``seed`` with ``profile`` orientations."""
    return summarize_samples(collect_readings(lab, n, seed, profile=profile))


@dataclass(frozen=True)
class RestrictedTradeoff:
    """Every training profile x method x test profile, as rows ``{train, test, method, evaluated,
    position_mm, orientation_deg, orientation_bias_deg, ...}`` (see :func:`restricted_tradeoff`)."""

    lab: str
    train_samples: int
    test_samples: int
    seed: int
    rows: list[dict]

    def to_json(self) -> dict:
        return {"lab": self.lab, "train_samples": self.train_samples, "test_samples": self.test_samples,
                "seed": self.seed, "rows": self.rows}


def restricted_tradeoff(lab, train_n: int, test_n: int, seed: int = 0, methods=DEFAULT_METHODS,
                        on_step=None) -> RestrictedTradeoff:
    """Build every method from ``train_n`` samples of each orientation profile of ``lab``; score each
    model on ``test_n`` independent samples of each profile.

    Training sessions use seed ``2 seed + 1``, test sessions ``2 seed + 2`` (independent). Each
    test profile's quiet samples are scored only where *every* model has data, so all rows of
    one test profile share the same samples. ``on_step()`` after each model is built.
    """
    models = {}
    for tp in ORIENTATION_PROFILES:
        train = profile_samples(lab, train_n, 2 * seed + 1, tp)
        for m in methods:
            models[tp, m] = build_model(m, train, provenance={"lab": lab.name, "orientations": tp}, bound=False)
            if on_step is not None:
                on_step()
    rows = []
    for test_p in ORIENTATION_PROFILES:
        test = profile_samples(lab, test_n, 2 * seed + 2, test_p)
        test = test.subset(test.quiet_mask())
        common = np.logical_and.reduce([mod.inside(test.tracker_position_m) for mod in models.values()])
        test = test.subset(common)
        for (tp, m), mod in models.items():
            _, q = mod.correct(test.tracker_position_m, test.tracker_quat_wxyz)
            rows.append({"train": tp, "test": test_p, **score(mod, test),
                         "orientation_bias_deg": orientation_bias_deg(test.truth_quat_wxyz, q),
                         "orientation_bias_before_deg": orientation_bias_deg(test.truth_quat_wxyz,
                                                                             test.tracker_quat_wxyz)})
    return RestrictedTradeoff(lab.name, train_n, test_n, seed, rows)
