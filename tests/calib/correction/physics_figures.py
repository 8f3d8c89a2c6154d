"""The figures of benchmarks/RESULTS.md ("Physics"): method ``physics`` against ``lut`` and
``orientation-poly`` on the simulated UNC lab and on labs the model does not share, on a random
and on an orientation split, and with ≤ 1000 samples against the 3D table from 12801.

    OPENBLAS_NUM_THREADS=1 python tests/calib/correction/physics_figures.py [LAB ...]

(LAB: ``unc-lab`` or a perturbation of :mod:`physics_labs`; default all; ~1 min per lab.)
Not a test: the tests pin modest versions of these figures (test_physics.py).
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from physics_labs import PERTURBATIONS, orientation_split, perturbed_lab  # noqa: E402

from arreg.app.studies.orientation_dependence import collected_samples  # noqa: E402
from arreg.calib.correction import build_model  # noqa: E402
from arreg.calib.metrics import orientation_error_deg, position_error_m  # noqa: E402
from arreg.tracking.resources import lab_path  # noqa: E402
from arreg.tracking.sim.lab import Lab  # noqa: E402

METHODS = ("lut", "orientation-poly", "physics")
PAPER_SAMPLES = 12801
FEW_SAMPLES = 1000
WITHIN_DEG = 50.0  # training orientations within 50° of the reference, test ≥ 90° from it


def _quiet(s):
    return s.subset(s.quiet_mask())


def _errors(model, test):
    p, q = model.correct(test.tracker_position_m, test.tracker_quat_wxyz)
    return 1e3 * position_error_m(p, test.truth_position_m).mean(), orientation_error_deg(q, test.truth_quat_wxyz).mean()


def split_figures(train, test, paper_lut=None) -> dict:
    """Mean errors of each method (and of physics from FEW_SAMPLES of ``train``) on ``test``
    inside the 3D table; ratios against the table from ``train`` (or ``paper_lut``)."""
    models = {m: build_model(m, train, bound=False) for m in METHODS}
    few = train.subset(np.arange(len(train)) < FEW_SAMPLES)
    models[f"physics-{FEW_SAMPLES}"] = build_model("physics", few, bound=False)
    lut = paper_lut or models["lut"]
    test = test.subset(lut.inside(test.tracker_position_m))
    out = {"train": len(train), "test": len(test), "lut_from": PAPER_SAMPLES if paper_lut else len(train),
           "raw": (1e3 * position_error_m(test.tracker_position_m, test.truth_position_m).mean(),
                   orientation_error_deg(test.tracker_quat_wxyz, test.truth_quat_wxyz).mean())}
    ref = _errors(lut, test)
    for name, model in models.items():
        pos, ori = _errors(model, test)
        ph = model.metadata.get("physics")
        out[name] = {"position_mm": pos, "orientation_deg": ori, "position_x_lut": pos / ref[0],
                     "orientation_x_lut": ori / ref[1], "accepted": None if ph is None else ph["accepted"]}
    return out


def lab_figures(name: str) -> dict:
    lab = Lab.from_toml(lab_path("unc-lab")) if name == "unc-lab" else perturbed_lab(name)
    train = collected_samples(lab, PAPER_SAMPLES, seed=1)
    test = _quiet(collected_samples(lab, 4000, seed=2))
    random = split_figures(train, test)
    paper_lut = build_model("lut", train, bound=False)
    pool = _quiet(collected_samples(lab, 30000, seed=3))
    tr, te = orientation_split(pool, WITHIN_DEG)
    return {"random": random, "orientation": split_figures(tr, te, paper_lut=None),
            "orientation_few_vs_paper_lut": split_figures(tr, te, paper_lut=paper_lut)}


def main(names) -> None:
    for name in names:
        fig = lab_figures(name)
        for split, f in fig.items():
            print(f"{name:9} {split:28} train {f['train']:5} test {f['test']:5} (lut from {f['lut_from']}) "
                  f"raw {f['raw'][0]:6.2f} mm {f['raw'][1]:5.2f} deg", flush=True)
            for m in (*METHODS, f"physics-{FEW_SAMPLES}"):
                r = f[m]
                acc = "" if r["accepted"] is None else (" (model kept)" if r["accepted"] else " (FELL BACK)")
                print(f"    {m:18} {r['position_mm']:6.2f} mm {r['position_x_lut']:6.3f}x  "
                      f"{r['orientation_deg']:6.3f} deg {r['orientation_x_lut']:6.3f}x{acc}", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:] or ("unc-lab", *PERTURBATIONS))
