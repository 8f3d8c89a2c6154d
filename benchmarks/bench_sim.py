"""Simulated readings per second: the batched physics + solver vs one reading at a time.

Both paths run the same code (``Lab.measure`` on the UNC lab, noise and 14-bit output on);
the baseline calls it with one pose per call, the way a naive per-reading loop would. Also
times a whole ``arreg sim collect`` session in-process (12801 samples × 14 readings).
"""
from __future__ import annotations

import numpy as np

from benchmarks.timing import median_seconds
from arreg.tracking.resources import lab_path
from arreg.tracking.sim.lab import Lab
from arreg.tracking.sim.operator import collect_readings, human_orientations
from arreg.tracking.sim.survey import survey_positions_in_shell

BATCH = 20000
LOOP = 300
REPEATS = 5


def main() -> dict:
    lab = Lab.from_toml(lab_path("unc-lab"))
    rng = np.random.default_rng(0)
    p = survey_positions_in_shell(0.3, 2.0, BATCH, rng)
    q = human_orientations(rng.random((BATCH, 3)), lab.config["operator"])

    def batched():
        lab.measure(p, q, np.random.default_rng(1))

    def one_at_a_time():
        g = np.random.default_rng(1)
        for i in range(LOOP):
            lab.measure(p[i:i + 1], q[i:i + 1], g)

    t_batch = median_seconds(batched, REPEATS)
    t_loop = median_seconds(one_at_a_time, REPEATS)
    t_collect = median_seconds(lambda: collect_readings(lab, 12801, seed=1), repeats=3)
    rate_batch, rate_loop = BATCH / t_batch, LOOP / t_loop
    results = {"batched_readings_per_s": rate_batch, "loop_readings_per_s": rate_loop,
               "speedup_vs_loop": rate_batch / rate_loop, "collect_12801_samples_s": t_collect}
    print(f"{'path':32s} {'readings/s':>12s}")
    print(f"{'one pose per call (baseline)':32s} {rate_loop:12.0f}")
    print(f"{'batched, %d poses per call' % BATCH:32s} {rate_batch:12.0f}   x{rate_batch / rate_loop:.0f}")
    print(f"collect 12801 samples (179214 readings, no CSV): {t_collect:.1f} s   (medians of {REPEATS}/3 runs)")
    return results


if __name__ == "__main__":
    main()
