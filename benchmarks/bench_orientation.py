"""Orientation-aware correction speed: one reading through the Python API
(target ≤ 100 µs), batch throughput and build time, against the paper's 3D table (``lut``)
and scipy's RegularGridInterpolator (position only) measured in the same run.

    python -m benchmarks.run orientation

Data: 12801 still samples from the simulated UNC lab (``arreg.app.studies.orientation_dependence``).
"""
from __future__ import annotations

import numpy as np
from scipy.interpolate import RegularGridInterpolator

from benchmarks.timing import median_seconds
from arreg.calib import rotations as rot
from arreg.calib.correction import build_model

METHODS = ("lut", "orientation-lut", "orientation-poly")
N_BATCH = 10 ** 6
N_SINGLE = 2000


def main() -> dict:
    from arreg.app.studies.orientation_dependence import PAPER_SAMPLES, random_samples
    from arreg.tracking.resources import lab_path
    from arreg.tracking.sim.lab import Lab

    samples = random_samples(Lab.from_toml(lab_path("unc-lab")), PAPER_SAMPLES, seed=1)
    models, build_s = {}, {}
    for m in METHODS:
        build_s[m] = median_seconds(lambda m=m: models.__setitem__(m, build_model(m, samples, bound=False)), repeats=1, warmup=0)

    g = models["lut"].grid
    rng = np.random.default_rng(2)
    p = rng.uniform(g.origin_m, g.origin_m + g.resolution_m * (np.array(g.shape) - 1), (N_BATCH, 3))
    q = rot.normalize(rng.normal(size=(N_BATCH, 4)))
    axes = [g.origin_m[d] + g.resolution_m * np.arange(g.shape[d]) for d in range(3)]
    rgi = RegularGridInterpolator(axes, models["lut"].delta_m, bounds_error=False, fill_value=None)

    one_p, one_q = p[:N_SINGLE], q[:N_SINGLE]
    rgi_one = median_seconds(lambda: [rgi(x) for x in one_p], repeats=3) / N_SINGLE
    # single readings first, every method in turn per repeat, so a burst of load on the shared
    # machine hits them alike; then the batches
    runs = {m: [] for m in models}
    for _ in range(5):
        for m, model in models.items():
            runs[m].append(median_seconds(lambda: [model.correct_one(x, y) for x, y in zip(one_p, one_q)],
                                          repeats=1, warmup=1) / N_SINGLE)
    single = {m: float(np.median(v)) for m, v in runs.items()}
    batch = {m: median_seconds(lambda: model.correct(p, q), repeats=3) for m, model in models.items()}

    res = {"data": "unc-lab still samples", "samples": PAPER_SAMPLES, "rgi_single_us": rgi_one * 1e6}
    print(f"{PAPER_SAMPLES} samples; one reading = median over 5 runs of {N_SINGLE} calls; "
          f"batch = {N_BATCH:.0e} readings, median of 3")
    print(f"{'method':18}{'build s':>9}{'one us':>9}{'x lut':>7}{'x RGI':>7}{'batch s':>9}{'M/s':>7}{'x lut':>7}")
    for m in METHODS:
        res[m] = {"build_s": build_s[m], "single_us": single[m] * 1e6, "single_vs_lut": single[m] / single["lut"],
                  "single_vs_rgi_position_only": single[m] / rgi_one, "batch_1e6_s": batch[m],
                  "batch_readings_per_s": N_BATCH / batch[m], "batch_vs_lut": batch[m] / batch["lut"]}
        r = res[m]
        print(f"{m:18}{r['build_s']:9.2f}{r['single_us']:9.1f}{r['single_vs_lut']:7.2f}"
              f"{r['single_vs_rgi_position_only']:7.2f}{r['batch_1e6_s']:9.2f}{r['batch_readings_per_s'] / 1e6:7.2f}"
              f"{r['batch_vs_lut']:7.2f}")
    print(f"RegularGridInterpolator, one point, position only: {rgi_one * 1e6:.1f} us")
    return res


if __name__ == "__main__":
    main()
