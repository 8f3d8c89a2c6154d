"""The drift check's false-alarm and detection rates on the simulated lab (benchmarks/RESULTS.md, "Drift check").

A 12801-sample unc-lab session builds the table; fresh sessions of 20 readings are drawn from a
pool of 3000 fresh samples (new seed) of unc-lab (nothing changed) and of unc-lab-cart (the
same poses and noise, with the cart: a 2.0 mm mean change over the volume).
"""
import numpy as np
import pytest

from arreg.calib.correction import build_model
from arreg.calib.correction.drift_check import RECALIBRATE, check_drift
from arreg.calib.samples import summarize_samples
from arreg.tracking.resources import lab_path
from arreg.tracking.sim.lab import Lab
from arreg.tracking.sim.operator import collect_readings

SESSIONS, N = 150, 20


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_false_alarms_and_detections_on_the_simulated_lab():
    base, cart = Lab.from_toml(lab_path("unc-lab")), Lab.from_toml(lab_path("unc-lab-cart"))
    model = build_model("lut", summarize_samples(collect_readings(base, 12801, seed=0)))
    s0 = summarize_samples(collect_readings(base, 3000, seed=101))
    s1 = summarize_samples(collect_readings(cart, 3000, seed=101))
    keep = s0.quiet_mask() & s1.quiet_mask() & model.inside(s0.tracker_position_m) & model.inside(s1.tracker_position_m)
    s0, s1 = s0.subset(keep), s1.subset(keep)
    rng = np.random.default_rng(1)
    x = s0.tracker_position_m[:, 0]
    draws = {"random": lambda: rng.choice(len(x), N, replace=False),
             "cart side": lambda: rng.choice(np.flatnonzero(x >= np.median(x)), N, replace=False)}
    rates = {}
    for where, draw in draws.items():
        alarms = np.zeros(2)
        for _ in range(SESSIONS):
            ids = draw()
            for k, s in enumerate((s0, s1)):
                alarms[k] += check_drift(model, s.tracker_position_m[ids], s.tracker_quat_wxyz[ids],
                                         s.truth_position_m[ids]).verdict == RECALIBRATE
        rates[where] = alarms / SESSIONS
    # RESULTS.md (500 sessions): random 1.0 % false alarms / 86 % detected; cart side 0.8 % / 98.4 %.
    assert rates["random"][0] <= 0.05 and rates["cart side"][0] <= 0.06
    assert rates["random"][1] >= 0.78  # the 90 % needs ~30 readings (93 %) for this cart
    assert rates["cart side"][1] >= 0.95
