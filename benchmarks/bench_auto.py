"""``--method auto`` on independent test sets: does the cross-validated choice hold up?

    python -m benchmarks.run auto

Two training sets, each with a test set from another seed:

* ``unc-lab``: the simulated UNC lab, 12801 training samples (seed 1, the paper's table size),
  2000 test samples (seed 2). Times the whole selection.
* ``bumps``: a smooth synthetic field of localised bumps
  (:func:`arreg.calib.correction.synthetic.bump_distortion_m`), 400 sparse training samples in
  a 0.8 m ball (seed 1), 0.2 mm / 0.01° reading noise, 2000 test samples (seed 2) — the kind of
  set where a published comparison found the table removing 86-88 % of the error and a
  multiquadric RBF 99 %.

For every candidate: its cross-validated score and, refitted on all training samples, its
score on the test set (every test sample, inside the model or not). Then the chosen model
against the default ``lut`` on the test set, and the share of the position error each removes.
"""
from __future__ import annotations

import time
from dataclasses import asdict

import numpy as np

from arreg.calib.correction import build_model
from arreg.calib.correction.auto_select import MM_PER_DEG, sample_scores, select_method
from arreg.calib.correction.synthetic import bump_distortion_m, make_samples
from arreg.calib.correction.table_options import TableOptions
from arreg.calib.noise_cutoffs import NoiseCutoffs
from arreg.calib.samples import summarize_samples

CUTOFFS = asdict(NoiseCutoffs())


def unc_lab(n: int, seed: int):
    from arreg.tracking.resources import lab_path
    from arreg.tracking.sim.lab import Lab
    from arreg.tracking.sim.operator import collect_readings
    return summarize_samples(collect_readings(Lab.from_toml(lab_path("unc-lab")), n, seed))


def bumps(n: int, seed: int, radius_m: float = 0.8):
    return make_samples(n, seed=seed, radius_m=radius_m, noise_pos_m=0.0002, noise_deg=0.01,
                        position_distortion=bump_distortion_m)


def test_score(model, test) -> tuple[float, float, float]:
    pos, ori = sample_scores(model, test)
    return float(np.mean(pos + MM_PER_DEG * ori)), float(pos.mean()), float(ori.mean())


def run(name: str, train, test) -> dict:
    quiet_test = test.subset(test.quiet_mask(**CUTOFFS))
    t0 = time.perf_counter()
    sel = select_method(train, asdict(TableOptions()), error_frame="world", cutoffs=CUTOFFS)
    seconds = time.perf_counter() - t0
    before = float(np.mean(1000 * np.linalg.norm(quiet_test.tracker_position_m - quiet_test.truth_position_m, axis=1)))
    rows = []
    print(f"\n{name}: {len(train)} training, {len(quiet_test)} quiet test samples; selection {seconds:.1f} s")
    print(f"{'candidate':46s} {'CV score':>14s} {'test score':>10s} {'test mm':>8s} {'test deg':>8s} {'CV s':>6s}")
    for s in sel.scored:
        c = s.candidate
        try:
            m = build_model(c.method, train, error_frame="world", bound=False, **CUTOFFS, **c.params)
            ts, tp, to = test_score(m, quiet_test)
        except ValueError:
            ts = tp = to = float("nan")
        rows.append({"name": c.name, "cv_score": s.score, "cv_se": s.score_se, "test_score": ts,
                     "test_position_mm": tp, "test_orientation_deg": to, "cv_seconds": s.seconds})
        mark = " <- chosen" if c == sel.chosen else ""
        print(f"{c.name:46s} {s.score:7.3f} ±{s.score_se:5.3f} {ts:10.3f} {tp:8.3f} {to:8.3f} {s.seconds:6.1f}{mark}")
    chosen = next(r for r in rows if r["name"] == sel.chosen.name)
    default = rows[0]
    best_test = min(rows, key=lambda r: r["test_score"])
    out = {"training": len(train), "test": len(quiet_test), "seconds": seconds, "chosen": sel.chosen.name,
           "reason": sel.reason, "before_position_mm": before, "candidates": rows,
           "default_test_score": default["test_score"], "chosen_test_score": chosen["test_score"],
           "best_test": best_test["name"],
           "default_removed_percent": 100 * (1 - default["test_position_mm"] / before),
           "chosen_removed_percent": 100 * (1 - chosen["test_position_mm"] / before)}
    print(f"chosen {sel.chosen.name} ({sel.reason})")
    print(f"test score: chosen {chosen['test_score']:.3f}, default {default['test_score']:.3f}, best on test "
          f"{best_test['name']} {best_test['test_score']:.3f}; position error removed: default "
          f"{out['default_removed_percent']:.1f} %, chosen {out['chosen_removed_percent']:.1f} % (before {before:.2f} mm)")
    return out


def main() -> dict:
    return {"bumps": run("bumps", bumps(400, 1), bumps(2000, 2, 0.75)),
            "unc-lab": run("unc-lab", unc_lab(12801, 1), unc_lab(2000, 2))}


if __name__ == "__main__":
    main()
