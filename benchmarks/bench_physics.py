"""Method ``physics``: one reading through the Python API (target ≤ 100 µs), batch throughput,
build time, and the random-split accuracy, against ``lut`` and ``orientation-poly`` in the
same run.

    python -m benchmarks.run physics

Data: the simulated UNC lab's operator session (seed 1) for training, another (seed 2) for
testing, quiet samples only, scored inside the 3D table. The orientation split and the
perturbed labs are in ``tests/calib/correction/physics_figures.py`` (they use the tests'
split helper; see benchmarks/RESULTS.md, "Physics").
"""
from __future__ import annotations

import numpy as np

from benchmarks.timing import median_seconds
from arreg.calib.correction import build_model
from arreg.calib.metrics import orientation_error_deg, position_error_m

METHODS = ("lut", "orientation-poly", "physics")
TRAIN_SAMPLES = 12801  # the paper's table
TEST_SAMPLES = 4000
N_SINGLE = 2000
N_BATCH = 10 ** 5


def main() -> dict:
    from arreg.app.studies.orientation_dependence import collected_samples
    from arreg.tracking.resources import lab_path
    from arreg.tracking.sim.lab import Lab

    lab = Lab.from_toml(lab_path("unc-lab"))
    train = collected_samples(lab, TRAIN_SAMPLES, seed=1)
    test = collected_samples(lab, TEST_SAMPLES, seed=2)
    test = test.subset(test.quiet_mask())
    models, build_s = {}, {}
    for m in METHODS:
        build_s[m] = median_seconds(lambda m=m: models.__setitem__(m, build_model(m, train, bound=False)),
                                    repeats=1, warmup=0)
    test = test.subset(models["lut"].inside(test.tracker_position_m))
    p, q = test.tracker_position_m, test.tracker_quat_wxyz
    one_p, one_q = p[:N_SINGLE], q[:N_SINGLE]
    for model in models.values():  # compile numba kernels outside the timing
        model.correct_one(one_p[0], one_q[0])
    runs = {m: [] for m in models}
    for _ in range(5):  # every method in turn per repeat, so a burst of load hits them alike
        for m, model in models.items():
            runs[m].append(median_seconds(lambda: [model.correct_one(x, y) for x, y in zip(one_p, one_q)],
                                          repeats=1, warmup=1) / N_SINGLE)
    single = {m: float(np.median(v)) for m, v in runs.items()}
    rng = np.random.default_rng(3)
    pick = rng.integers(0, len(p), N_BATCH)
    batch = {m: median_seconds(lambda: model.correct(p[pick], q[pick]), repeats=3) for m, model in models.items()}

    raw_pos = 1e3 * position_error_m(p, test.truth_position_m).mean()
    raw_ori = orientation_error_deg(q, test.truth_quat_wxyz).mean()
    res = {"data": "unc-lab operator sessions", "train_samples": TRAIN_SAMPLES, "test_samples": len(test),
           "raw_position_mm": raw_pos, "raw_orientation_deg": raw_ori,
           "physics_accepted": models["physics"].metadata["physics"]["accepted"]}
    print(f"train {TRAIN_SAMPLES} samples (seed 1), test {len(test)} quiet samples inside the table (seed 2); "
          f"raw {raw_pos:.2f} mm, {raw_ori:.3f} deg; one reading = median over 5 runs of {N_SINGLE} calls")
    print(f"{'method':18}{'build s':>9}{'one us':>9}{'x o-poly':>9}{'batch/s':>10}{'pos mm':>8}{'x lut':>7}"
          f"{'ori deg':>9}{'x lut':>7}")
    lut_err = None
    for m, model in models.items():
        cp, cq = model.correct(p, q)
        pos = 1e3 * position_error_m(cp, test.truth_position_m).mean()
        ori = orientation_error_deg(cq, test.truth_quat_wxyz).mean()
        lut_err = lut_err or (pos, ori)
        res[m] = {"build_s": build_s[m], "single_us": single[m] * 1e6,
                  "single_vs_orientation_poly": single[m] / single["orientation-poly"],
                  "batch_readings_per_s": N_BATCH / batch[m], "position_mm": pos, "orientation_deg": ori,
                  "position_vs_lut": pos / lut_err[0], "orientation_vs_lut": ori / lut_err[1]}
        r = res[m]
        print(f"{m:18}{r['build_s']:9.2f}{r['single_us']:9.1f}{r['single_vs_orientation_poly']:9.2f}"
              f"{r['batch_readings_per_s']:10.3g}{pos:8.2f}{r['position_vs_lut']:7.3f}{ori:9.3f}"
              f"{r['orientation_vs_lut']:7.3f}")
    return res


if __name__ == "__main__":
    main()
