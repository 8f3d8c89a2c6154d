"""How tracker error depends on orientation, measured with the simulated lab (paper §4.7).

Three experiments, all on :class:`arreg.tracking.sim.lab.Lab` physics:

* :func:`fixed_position_study` — the paper's §4.7 experiment (one position, many
  orientations) at several positions across the volume, for orientation *and* position
  error, and how much of what a position-only (3D) correction must leave is explained by a
  model of orientation at that position;
* :func:`compare_methods` — every correction method trained on one set and scored on an
  independent one, against the 3D table and against no correction;
* :func:`budget_curve` — error after correction against the number of collection samples.

The §4.7 sweeps use *still* samples (11 FOB and 3 arm readings at one true pose, each
with the lab's own noise, through the simulator's FOB and arm models). Methods are
compared on the simulated operator's collection sessions by default (or still samples).
Test samples are scored only when quiet by the paper's §3.2 cut-offs (a moving sample's
truth does not match its tracker readings). :mod:`arreg.app.studies.orientation_results` runs
these as ``arreg orientation study|compare|budget`` does.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from arreg.calib import rotations as rot
from arreg.calib.correction import build_model
from arreg.calib.correction.evaluate import evaluate
from arreg.calib.orientation_features import orientation_design
from arreg.calib.readings_csv import Readings
from arreg.calib.samples import SampleSet, summarize_samples
from arreg.tracking.sim.operator import (REGION_TRIES, Session, human_orientations, region_orientations,
                                         session_readings)

PAPER_SAMPLES = 12801  # the paper's table (§4.1)
PAPER_6D_FACTOR = 26  # §4.7: samples every 45° at each point multiply the budget by 26


def still_readings(lab, position_m: np.ndarray, quat_wxyz: np.ndarray, seed: int) -> Readings:
    """Interchange rows of still samples at true receiver2transmitter poses (S, 3), (S, 4): the
    operator's number of FOB and arm readings per sample, each with the lab's noise."""
    cfg = lab.config["operator"]
    n_t, n_u = cfg["tracker_readings"], cfg["truth_readings"]
    s = len(position_m)
    rng = np.random.default_rng(seed)
    session = Session(
        seed, np.arange(s), np.zeros(s, bool),
        np.broadcast_to(np.arange(n_t) / lab.measurement_rate_hz, (s, n_t)),
        np.repeat(position_m[:, None], n_t, axis=1), np.repeat(quat_wxyz[:, None], n_t, axis=1),
        np.broadcast_to(np.arange(n_u) / lab.faro.reading_rate_hz, (s, n_u)),
        np.repeat(position_m[:, None], n_u, axis=1), np.repeat(quat_wxyz[:, None], n_u, axis=1),
        rng.standard_normal((s, n_t, 3, 3)), rng.standard_normal((s, n_u, 6)))
    return session_readings(lab, session)


def measure_samples(lab, position_m: np.ndarray, quat_wxyz: np.ndarray, seed: int) -> SampleSet:
    """:func:`still_readings`, averaged per sample."""
    return summarize_samples(still_readings(lab, position_m, quat_wxyz, seed))


def random_poses(lab, n: int, seed: int, region=None) -> tuple[np.ndarray, np.ndarray]:
    """``n`` true poses uniform in the lab's ``[volume]`` box, held as the lab's operator holds the
    receiver (azimuth uniform, elevation and roll normal; only inside the
    :class:`~arreg.tracking.sim.orientation_region.OrientationRegion` ``region`` if given)."""
    rng = np.random.default_rng([seed, 0])
    lo, hi = (np.asarray(lab.config["volume"][k], float) for k in ("min_m", "max_m"))
    position = lo + rng.random((n, 3)) * (hi - lo)
    cfg = lab.config["operator"]
    if region is None:
        return position, human_orientations(rng.random((n, 3)), cfg)
    return position, region_orientations(rng.random((n, REGION_TRIES, 3)), cfg, "human", region)


def random_samples(lab, n: int, seed: int, region=None) -> SampleSet:
    """``n`` still samples at :func:`random_poses`."""
    return measure_samples(lab, *random_poses(lab, n, seed, region), seed)


SOURCES = ("operator", "still")


def collected_samples(lab, n: int, seed: int, source: str = "operator", region=None) -> SampleSet:
    """``n`` samples of session ``seed``: ``operator`` — the simulated operator's collection
    (:mod:`arreg.tracking.sim.operator`: arm reach, hand motion; noisy samples are there to be
    rejected) — or ``still`` — :func:`random_samples`; receiver orientations only inside
    ``region`` (an :class:`~arreg.tracking.sim.orientation_region.OrientationRegion`) if given."""
    if source == "still":
        return random_samples(lab, n, seed, region)
    if source != "operator":
        raise ValueError(f"sample source must be one of {', '.join(SOURCES)}, got {source!r}")
    from arreg.tracking.sim.operator import collect_readings
    return summarize_samples(collect_readings(lab, n, seed, region=region))


# --- §4.7 at several positions --------------------------------------------------------------

def study_positions(lab, per_axis: int = 2) -> np.ndarray:
    """(per_axis³ + 1, 3) positions: the ``[volume]`` box's centre and a grid at its quartiles
    (just the centre when ``per_axis`` is 1)."""
    lo, hi = (np.asarray(lab.config["volume"][k], float) for k in ("min_m", "max_m"))
    if per_axis < 2:
        return ((lo + hi) / 2)[None]
    fractions = np.linspace(0.25, 0.75, per_axis)
    grid = np.stack(np.meshgrid(*[lo[d] + fractions * (hi[d] - lo[d]) for d in range(3)], indexing="ij"), -1)
    return np.concatenate([((lo + hi) / 2)[None], grid.reshape(-1, 3)])


def orientation_grid(az_step_deg: float = 20.0, el_step_deg: float = 20.0, el_max_deg: float = 60.0,
                     rolls_deg=(-40.0, 0.0, 40.0)) -> np.ndarray:
    """(K, 3) azimuth, elevation, roll in degrees: the §4.7 sweep, extended to roll."""
    az = np.arange(-180.0, 180.0, az_step_deg)
    el = np.arange(-el_max_deg, el_max_deg + 1e-9, el_step_deg)
    return np.stack(np.meshgrid(az, el, np.asarray(rolls_deg, float), indexing="ij"), -1).reshape(-1, 3)


def _signed_errors(s: SampleSet) -> np.ndarray:
    """(S, 6): position error (mm) and world-frame rotation-vector error (deg), true − measured."""
    err_q = rot.quat_multiply(s.truth_quat_wxyz, rot.quat_conjugate(s.tracker_quat_wxyz))
    return np.concatenate([1e3 * (s.truth_position_m - s.tracker_position_m),
                           np.degrees(rot.rotvec_from_quat(err_q))], axis=1)


def explained_fraction(design: np.ndarray, y: np.ndarray, rng: np.random.Generator, ridge: float = 1e-3,
                       folds: int = 2) -> tuple[float, float]:
    """Cross-validated fraction of the variance of ``y`` (K, C) about its mean explained by a
    ridge model linear in ``design`` (K, F), and the RMS (of the vector norm) left unexplained.

    The mean is what a position-only correction removes at a fixed position; held-out folds keep
    reading noise from counting as explained.
    """
    fold = rng.permutation(len(y)) % folds
    pred = np.empty_like(y)
    for f in range(folds):
        tr, te = fold != f, fold == f
        a = design[tr]
        coef = np.linalg.solve(a.T @ a + ridge * np.eye(a.shape[1]), a.T @ y[tr])
        pred[te] = design[te] @ coef
    total = ((y - y.mean(axis=0)) ** 2).sum()
    left = ((y - pred) ** 2).sum()
    return float(1.0 - left / total) if total > 0 else float("nan"), float(np.sqrt(left / len(y)))


@dataclass
class PositionStudy:
    """One §4.7 sweep: K orientations at one true position (transmitter frame)."""

    position_m: np.ndarray  # (3,)
    angles_deg: np.ndarray  # (K, 3) true azimuth, elevation, roll
    position_error_mm: np.ndarray  # (K,)
    orientation_error_deg: np.ndarray  # (K,)
    stats: dict


def fixed_position_study(lab, positions_m: np.ndarray, angles_deg: np.ndarray, seed: int = 0) -> list[PositionStudy]:
    """The §4.7 experiment at each of ``positions_m`` (P, 3) over orientations ``angles_deg`` (K, 3)."""
    a = np.radians(angles_deg)
    quat = rot.quat_from_euler_zyx(a[:, 0], a[:, 1], a[:, 2])
    out = []
    for i, p in enumerate(np.asarray(positions_m, float)):
        s = measure_samples(lab, np.tile(p, (len(quat), 1)), quat, seed=seed * 1000 + i)
        y = _signed_errors(s)
        x = orientation_design(s.tracker_quat_wxyz)
        rng = np.random.default_rng([seed, i])
        pos_r2, pos_left = explained_fraction(x, y[:, :3], rng)
        ori_r2, ori_left = explained_fraction(x, y[:, 3:], rng)
        pos_err, ori_err = np.linalg.norm(y[:, :3], axis=1), np.linalg.norm(y[:, 3:], axis=1)
        rms = lambda v: float(np.sqrt((np.linalg.norm(v - v.mean(axis=0), axis=1) ** 2).mean()))  # noqa: E731
        stats = {
            "position_m": p.tolist(), "range_m": float(np.linalg.norm(p)), "orientations": int(len(quat)),
            "position_error_mm": {"mean": float(pos_err.mean()), "min": float(pos_err.min()),
                                  "max": float(pos_err.max())},
            "orientation_error_deg": {"mean": float(ori_err.mean()), "min": float(ori_err.min()),
                                      "max": float(ori_err.max())},
            # what the best position-only correction at this point leaves (RMS about the mean) ...
            "position_left_by_3d_mm": rms(y[:, :3]), "orientation_left_by_3d_deg": rms(y[:, 3:]),
            # ... as a share of the mean squared error at this point (1: all of it varies with R)
            "position_orientation_dependent_share": rms(y[:, :3]) ** 2 / float((pos_err ** 2).mean()),
            "orientation_orientation_dependent_share": rms(y[:, 3:]) ** 2 / float((ori_err ** 2).mean()),
            # ... how much of it a model of orientation explains, and what is left after that
            "position_explained_by_orientation": pos_r2, "orientation_explained_by_orientation": ori_r2,
            "position_left_by_orientation_model_mm": pos_left, "orientation_left_by_orientation_model_deg": ori_left,
        }
        out.append(PositionStudy(p, np.asarray(angles_deg, float), pos_err, ori_err, stats))
    return out


# --- methods and budgets --------------------------------------------------------------------

def score(model, test: SampleSet) -> dict:
    """The evaluation of ``model`` on ``test`` (inside the model), flattened to the numbers compared."""
    r = evaluate(model, test)
    return {"method": model.method, "evaluated": r["evaluated"],
            "position_mm": r["position_mm"]["after"]["mean"], "orientation_deg": r["orientation_deg"]["after"]["mean"],
            "position_before_mm": r["position_mm"]["before"]["mean"],
            "orientation_before_deg": r["orientation_deg"]["before"]["mean"],
            "worse_position": r["worse"]["position"], "worse_orientation": r["worse"]["orientation"]}


def compare_methods(train: SampleSet, test: SampleSet, methods: list[str], provenance: dict | None = None,
                    reference: str = "lut") -> list[dict]:
    """Build every method on ``train``; score on the ``test`` samples inside the ``reference`` model
    (one common test set), with ratios against the reference and against no correction."""
    models = {m: build_model(m, train, provenance=provenance, bound=False) for m in dict.fromkeys([reference, *methods])}
    test = test.subset(test.quiet_mask())
    common = test.subset(models[reference].inside(test.tracker_position_m))
    rows = [score(models[m], common) for m in models]
    ref = rows[0]
    for r in rows:
        r["position_vs_reference"] = r["position_mm"] / ref["position_mm"]
        r["orientation_vs_reference"] = r["orientation_deg"] / ref["orientation_deg"]
        r["orientation_vs_uncorrected"] = r["orientation_deg"] / r["orientation_before_deg"]
        r["position_vs_uncorrected"] = r["position_mm"] / r["position_before_mm"]
    return rows


def budget_curve(train: SampleSet, test: SampleSet, budgets: list[int], methods: list[str],
                 on_step=None, reference_samples: int | None = None) -> list[dict]:
    """For each budget N, every method built on the first N samples of ``train`` (as if collection
    stopped there), scored on the ``test`` samples inside the largest budget's 3D table (and
    inside its own model).

    With ``reference_samples`` each row also holds the model and the 3D table built from that
    many samples scored on the same test samples, those inside both (``same_samples_evaluated``,
    ``same_position_mm``, ``same_orientation_deg``, ``reference_position_mm``,
    ``reference_orientation_deg``): a small model covers a smaller volume, where the table is
    better than its all-volume mean.
    """
    if max(budgets) > len(train):
        raise ValueError(f"largest budget {max(budgets)} exceeds the {len(train)} training samples")
    biggest = build_model("lut", train.subset(np.arange(max(budgets))), bound=False)
    test = test.subset(test.quiet_mask())
    common = test.subset(biggest.inside(test.tracker_position_m))
    reference = None if reference_samples is None else build_model(
        "lut", train.subset(np.arange(reference_samples)), bound=False)
    rows = []
    for n in sorted(budgets):
        part = train.subset(np.arange(n))
        for m in methods:
            model = build_model(m, part, bound=False)
            row = {"samples": int(n), **score(model, common)}
            if reference is not None:
                both = common.subset(model.inside(common.tracker_position_m) & reference.inside(common.tracker_position_m))
                own, ref = score(model, both), score(reference, both)
                row.update(same_samples_evaluated=own["evaluated"], same_position_mm=own["position_mm"],
                           same_orientation_deg=own["orientation_deg"], reference_position_mm=ref["position_mm"],
                           reference_orientation_deg=ref["orientation_deg"])
            rows.append(row)
            if on_step is not None:
                on_step()
    return rows


def samples_to_beat(rows: list[dict], method: str) -> int | None:
    """Smallest budget at which ``method`` is at most the reference table's error in both position
    and orientation on the same test samples (rows from :func:`budget_curve` with a reference)."""
    ok = [r["samples"] for r in rows if r["method"] == method and "reference_position_mm" in r
          and r["same_position_mm"] <= r["reference_position_mm"]
          and r["same_orientation_deg"] <= r["reference_orientation_deg"]]
    return min(ok) if ok else None


def samples_to_match(rows: list[dict], method: str, target_deg: float) -> int | None:
    """Smallest budget at which ``method``'s orientation error is ≤ ``target_deg`` (None: never)."""
    ok = [r["samples"] for r in rows if r["method"] == method and r["orientation_deg"] <= target_deg]
    return min(ok) if ok else None
