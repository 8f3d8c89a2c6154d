"""The paper's experiments (§4.2–§4.5, §4.7) on the simulated labs, each beside the paper's numbers.

* ``dependent`` (§4.3): the table corrects the samples it was built from (a sanity check);
* ``independent`` (§4.4): three independent test sets; also which orientation error frame
  corrects better, and the baselines (polynomial, RBF) on the same test samples;
* ``outdoor`` (§4.5): uncorrected error in the metal-poor outdoor lab within 1 m,
  against the corrected lab error;
* ``orientation`` (§4.7): receiver held at one position and turned through azimuth and
  elevation — if orientation error depended on position only it would not vary;
* ``resolution`` (§4.2): the table-resolution metric.

All share one :class:`Context`, which collects each data set once; :func:`run_experiments`
runs several of them (``arreg experiment``).
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from arreg.calib import rotations as rot
from arreg.calib.averaging import average_positions, average_quaternions
from arreg.calib.correction import build_model
from arreg.calib.correction.evaluate import evaluate, reduction_percent
from arreg.calib.correction.resolution import table_resolution_error
from arreg.calib.metrics import orientation_error_deg, position_error_m
from arreg.calib.samples import SampleSet, summarize_samples
from arreg.tracking.resources import lab_path
from arreg.tracking.sim.lab import Lab
from arreg.tracking.sim.operator import collect_readings

from arreg.app.report.paper import PAPER as PAPER_NUMBERS

# The paper's numbers live in one place (app/report/paper.py); the experiments keep their own
# shapes: outdoor figures without the before/after level, the resolution metric under "resolution".
PAPER = {
    "dependent": PAPER_NUMBERS["dependent"],
    "independent": PAPER_NUMBERS["independent"],
    "outdoor": {"samples": PAPER_NUMBERS["outdoors"]["samples"],
                "position_mm": PAPER_NUMBERS["outdoors"]["position_mm"]["before"],
                "orientation_deg": PAPER_NUMBERS["outdoors"]["orientation_deg"]["before"]},
    "resolution": PAPER_NUMBERS["table_resolution"],
}
TARGETS = {"position_reduction_percent": 75.0, "orientation_reduction_percent": 40.0}
BASELINES = ("polynomial", "rbf-thin-plate", "rbf-multiquadric")


@dataclass
class Context:
    """Labs, sample counts and seeds of one run; data sets and tables are made on first use."""

    lab: str = "unc-lab"
    outdoor_lab: str = "outdoors"
    samples: int = 12801
    test_samples: int = 300  # per independent test set (three sets)
    seed: int = 1
    _cache: dict = field(default_factory=dict, repr=False)

    def _once(self, key, make):
        if key not in self._cache:
            self._cache[key] = make()
        return self._cache[key]

    def lab_model(self, name: str) -> Lab:
        return self._once(("lab", name), lambda: Lab.from_toml(lab_path(name)))

    def collect(self, lab: str, n: int, seed: int) -> SampleSet:
        return self._once(("data", lab, n, seed),
                          lambda: summarize_samples(collect_readings(self.lab_model(lab), n, seed)))

    def training(self) -> SampleSet:
        return self.collect(self.lab, self.samples, self.seed)

    def tests(self) -> list[SampleSet]:
        return [self.collect(self.lab, self.test_samples, self.seed + 1000 + k) for k in range(3)]

    def model(self, method: str = "lut", error_frame: str | None = None):
        kw = {} if error_frame is None else {"error_frame": error_frame}
        prov = {"lab": self.lab, "seed": self.seed, "receiver_serial": self.lab_model(self.lab).receiver_serial}
        return self._once(("model", method, error_frame), lambda: build_model(method, self.training(), provenance=prov, bound=False, **kw))


def _quiet(s: SampleSet) -> SampleSet:
    return s.subset(s.quiet_mask())


def _concat(sets: list[SampleSet]) -> SampleSet:
    return SampleSet(**{f.name: np.concatenate([getattr(s, f.name) for s in sets]) for f in fields(SampleSet)})


def dependent(ctx: Context) -> dict:
    """§4.3: correct the (quiet) samples the table was built from."""
    r = evaluate(ctx.model(), _quiet(ctx.training()))
    return {"ours": r, "paper": PAPER["dependent"]}


def independent(ctx: Context) -> dict:
    """§4.4: three independent test sets; error-frame choice; baselines on the same samples."""
    lut = ctx.model()
    test = _quiet(_concat(ctx.tests()))
    inside = lut.inside(test.tracker_position_m)
    r = evaluate(lut, test)
    out = {"ours": r, "paper": PAPER["independent"],
           "reduction_percent": {"position": reduction_percent(r, "position_mm"),
                                 "orientation": reduction_percent(r, "orientation_deg")},
           "per_set": [evaluate(lut, _quiet(s)) for s in ctx.tests()]}
    frames = {}
    for frame in ("local", "world"):
        m = ctx.model("lut", frame)
        e = evaluate(m, test.subset(m.inside(test.tracker_position_m)))
        frames[frame] = {"orientation_deg_after_mean": e["orientation_deg"]["after"]["mean"],
                         "position_mm_after_mean": e["position_mm"]["after"]["mean"]}
    out["error_frames"] = frames
    out["better_error_frame"] = min(frames, key=lambda f: frames[f]["orientation_deg_after_mean"])
    methods = {"lut": r}
    for method in BASELINES:
        methods[method] = evaluate(ctx.model(method), test.subset(inside), include_outside=True)
    out["methods"] = methods
    out["orientation_dependent_position_mm"] = orientation_dependent_position_mm(ctx, test.subset(inside))
    out["targets"] = {"position_reduction_ok": out["reduction_percent"]["position"] >= TARGETS["position_reduction_percent"],
                      "orientation_reduction_ok": out["reduction_percent"]["orientation"] >= TARGETS["orientation_reduction_percent"]}
    return out


def orientation_dependent_position_mm(ctx: Context, test: SampleSet, n_positions: int = 100, k: int = 16) -> float:
    """How much of the position error no position-indexed correction can remove (estimate).

    At each of ``n_positions`` test positions the simulated receiver is turned through
    ``k`` orientations drawn like the operator's and measured without noise; the mean
    distance of those measurements from their own mean is the part of the position error
    that changes with orientation alone.
    """
    from arreg.tracking.sim.operator import human_orientations
    lab = ctx.lab_model(ctx.lab)
    rng = np.random.default_rng(ctx.seed + 4000)
    pos = test.truth_position_m[:n_positions]
    true_q = human_orientations(rng.uniform(size=(len(pos), k, 3)), lab.config["operator"]).reshape(-1, 4)
    measured, _ = lab.measure_from_normals(np.repeat(pos, k, axis=0), true_q, None, quantize=False)
    measured = measured.reshape(len(pos), k, 3)
    return float(1000 * np.linalg.norm(measured - measured.mean(axis=1, keepdims=True), axis=2).mean())


def outdoor(ctx: Context, n: int = 87) -> dict:
    """§4.5: uncorrected outdoor error within 1 m of the transmitter vs corrected lab error."""
    s = _quiet(ctx.collect(ctx.outdoor_lab, 4 * n, ctx.seed + 2000))
    near = np.linalg.norm(s.truth_position_m, axis=1) < 1.0
    s = s.subset(np.flatnonzero(near)[:n])
    pos = 1000 * position_error_m(s.tracker_position_m, s.truth_position_m)
    ori = orientation_error_deg(s.tracker_quat_wxyz, s.truth_quat_wxyz)
    lab = evaluate(ctx.model(), _quiet(_concat(ctx.tests())))
    ours = {"samples": int(len(s)), "position_mm": {"mean": float(pos.mean()), "max": float(pos.max())},
            "orientation_deg": {"mean": float(ori.mean()), "max": float(ori.max())}}
    corrected = {"position_mm": lab["position_mm"]["after"]["mean"], "orientation_deg": lab["orientation_deg"]["after"]["mean"]}
    return {"ours": ours, "paper": PAPER["outdoor"], "corrected_lab_mean": corrected,
            "corrected_lab_better": {"position": corrected["position_mm"] < ours["position_mm"]["mean"],
                                     "orientation": corrected["orientation_deg"] < ours["orientation_deg"]["mean"]}}


def orientation(ctx: Context, step_deg: float = 20.0, readings: int = 11) -> dict:
    """§4.7: orientation error at fixed positions over azimuth × elevation (roll 0), before and
    after the table. Truth is the commanded pose (the paper's apparatus held it within 6 mm)."""
    lab, lut = ctx.lab_model(ctx.lab), ctx.model()
    train = _quiet(ctx.training())
    inside = lut.inside(train.tracker_position_m)
    pts = train.truth_position_m[inside]
    dist = np.linalg.norm(pts, axis=1)
    trials = [pts[np.argsort(np.abs(dist - q))[0]] for q in np.quantile(dist, [0.3, 0.7])]
    az = np.radians(np.arange(-180.0, 180.0, step_deg))
    el = np.radians(np.arange(-80.0, 80.0 + 1e-9, step_deg))
    A, E = np.meshgrid(az, el, indexing="ij")
    true_q = rot.quat_from_euler_zyx(A.ravel(), E.ravel(), 0 * A.ravel())
    rng = np.random.default_rng(ctx.seed + 3000)
    out = []
    for k, position in enumerate(trials):
        n = len(true_q)
        true_p = np.tile(position, (n, 1))
        reps = [lab.measure(true_p, true_q, rng) for _ in range(readings)]
        mp = average_positions(np.stack([r[0] for r in reps], axis=1))
        mq = average_quaternions(np.stack([r[1] for r in reps], axis=1))
        cp, cq = lut.correct(mp, mq)
        before = orientation_error_deg(mq, true_q)
        after = orientation_error_deg(cq, true_q)
        out.append({"trial": k + 1, "position_m": position.tolist(), "orientations": int(n),
                    "measured_position_spread_mm": float(1000 * np.linalg.norm(mp - mp.mean(0), axis=1).max()),
                    "before_deg": {"mean": float(before.mean()), "min": float(before.min()), "max": float(before.max()),
                                   "std": float(before.std())},
                    "after_deg": {"mean": float(after.mean()), "min": float(after.min()), "max": float(after.max()),
                                  "std": float(after.std())},
                    "position_after_mm_mean": float(1000 * position_error_m(cp, true_p).mean()),
                    "grid_deg": {"azimuth": np.degrees(az).tolist(), "elevation": np.degrees(el).tolist(),
                                 "before": before.reshape(A.shape).tolist(), "after": after.reshape(A.shape).tolist()}})
    return {"ours": out, "paper": "orientation error is a coherent function of azimuth and elevation (Figure 11)"}


def resolution(ctx: Context) -> dict:
    """§4.2: interpolated vs computed table entries."""
    return {"ours": table_resolution_error(ctx.model()), "paper": PAPER["resolution"]}


EXPERIMENTS = {"dependent": dependent, "independent": independent, "outdoor": outdoor,
               "orientation": orientation, "resolution": resolution}


@dataclass(frozen=True)
class ExperimentResults:
    """Each experiment's result by name: ours beside the paper's (the shapes of the functions above)."""

    results: dict[str, dict]

    def to_json(self) -> dict:
        """The results by name; numpy numbers in them are made plain by ``json.dumps(..., default=float)``."""
        return self.results


def run_experiments(ctx: Context, names=None, on_start=None, on_done=None) -> ExperimentResults:
    """Run ``names`` (default: all, in :data:`EXPERIMENTS`' order) on one context.

    ``on_start(name)`` before and ``on_done(name, result)`` after each experiment.
    """
    results = {}
    for name in EXPERIMENTS if names is None else names:
        if on_start is not None:
            on_start(name)
        results[name] = EXPERIMENTS[name](ctx)
        if on_done is not None:
            on_done(name, results[name])
    return ExperimentResults(results)
