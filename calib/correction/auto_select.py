"""``--method auto``: every method and a few settings of each, scored by spatially blocked
cross-validation, the default kept unless something beats it by more than noise.

The score of a corrected sample is its position error in millimetres plus
:data:`MM_PER_DEG` × its orientation error in degrees (1 mm per degree: a 1° rotation error
moves a point 57 mm from the receiver — a tool tip, a camera's near field — by 1 mm). A
candidate's cross-validated score is the mean over every quiet sample, each predicted by the
candidate fitted without its fold; folds are cubes of :data:`BLOCK_M`
(:func:`~arreg.calib.correction.folds.spatial_folds`), so a sample's near neighbours are
never in its training data and a table is not flattered by interpolating across millimetres.

Choosing (the one-standard-error rule, Hastie, Tibshirani & Friedman, *The Elements of
Statistical Learning*, §7.10): the best-scoring candidate replaces the default (``lut`` with
the caller's table options) only when the default's score exceeds it by more than the best
candidate's standard error (the spread of its per-fold scores / √folds). Anything closer is
noise, and the default stays. Figures (unc-lab and a sparse synthetic set) are in
``benchmarks/RESULTS.md``, "Choosing a method (--method auto)".
"""
from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from typing import Callable

import numpy as np

from arreg.calib.correction.base import build_model
from arreg.calib.correction.folds import spatial_folds
from arreg.calib.metrics import orientation_error_deg, position_error_m
from arreg.calib.samples import SampleSet

DEFAULT_METHOD = "lut"
MM_PER_DEG = 1.0  # score = position mm + MM_PER_DEG * orientation deg
FOLDS = 5
BLOCK_M = 0.2  # cube side of the blocked folds: 4 table cells of the paper's 5 cm table
SEED = 0


@dataclass(frozen=True)
class Candidate:
    """One method with one setting: the keyword arguments :func:`build_model` gets."""

    method: str
    params: dict = field(default_factory=dict)

    @property
    def name(self) -> str:
        shown = {k: v for k, v in self.params.items() if not k.startswith("lut_") and k not in ("corners",
                                                                                              "min_samples", "min_weight")}
        return self.method + "".join(f" {k}={v}" for k, v in shown.items())


def candidates(table: dict) -> list[Candidate]:
    """The documented grid; the first is the default (``lut`` with ``table``, the caller's options).

    14 candidates: ``lut`` (the caller's; 5 cm with sigma 3.5 cm and 8 cm; 10 cm), ``polynomial``
    of degree 3, 4, 6, ``rbf-thin-plate``, ``rbf-multiquadric`` (epsilon 2 and 5, smoothing 1e-3;
    epsilon 5, smoothing 1e-2), ``orientation-lut``, ``orientation-poly`` and ``physics`` on the
    caller's table (``physics`` without its own held-out check: the folds here judge it).
    On 12801 samples one fold of all of them fits in ~22 s on one core, the orientation-aware two
    taking half of it.

    ``table`` holds :class:`~arreg.calib.correction.table_options.TableOptions` as a dict; the
    other ``lut`` settings keep its min_samples, min_weight and corners and change the smoothing
    (sigma, cut-off 3 sigma) and the spacing. The orientation-aware methods sit on ``table``.
    """
    base = dict(table)

    def lut(resolution, sigma):
        return Candidate("lut", {**base, "resolution": resolution, "sigma": sigma, "cutoff": round(3 * sigma, 6)})

    grid = [Candidate("lut", base), lut(0.05, 0.035), lut(0.05, 0.08), lut(0.1, 0.1)]
    grid += [Candidate("polynomial", {"degree": d}) for d in (3, 4, 6)]
    grid += [Candidate("rbf-thin-plate", {"smoothing": 1e-3})]  # 1e-4 and 1e-2 scored within 1 % of each other
    grid += [Candidate("rbf-multiquadric", {"epsilon": e, "smoothing": s}) for e, s in ((2.0, 1e-3), (5.0, 1e-3),
                                                                                      (5.0, 1e-2))]
    lut_prefixed = {f"lut_{k}": v for k, v in base.items()}
    grid += [Candidate("orientation-lut", lut_prefixed), Candidate("orientation-poly", lut_prefixed),
             Candidate("physics", {**lut_prefixed, "validate": False})]
    # the default first, and only once (the caller's table may equal one of the variants)
    out: list[Candidate] = []
    for c in grid:
        if c not in out:
            out.append(c)
    return out


@dataclass
class Scored:
    """A candidate's cross-validated figures (NaN and ``error`` set when a fold fit failed)."""

    candidate: Candidate
    score: float = math.nan  # mean over samples: position mm + MM_PER_DEG * orientation deg
    score_se: float = math.nan  # std of the per-fold scores / sqrt(folds)
    position_mm: float = math.nan
    orientation_deg: float = math.nan
    fold_scores: list = field(default_factory=list)
    seconds: float = 0.0
    error: str | None = None

    def to_json(self) -> dict:
        d = asdict(self)
        d.pop("candidate")
        d = {k: None if isinstance(v, float) and math.isnan(v) else v for k, v in d.items()}  # JSON has no NaN
        return {"name": self.candidate.name, "method": self.candidate.method, "params": self.candidate.params, **d}


@dataclass
class AutoSelection:
    """What ``--method auto`` decided, stored as the model's ``metadata["auto"]``."""

    chosen: Candidate
    scored: list[Scored]
    reason: str
    folds: int
    block_m: float
    samples: int

    def to_json(self) -> dict:
        return {"chosen": self.chosen.name, "chosen_method": self.chosen.method, "chosen_params": self.chosen.params,
                "reason": self.reason, "default": self.scored[0].candidate.name,
                "score": f"mean position error mm + {MM_PER_DEG:g} mm/deg x mean orientation error deg",
                "mm_per_deg": MM_PER_DEG, "rule": "one standard error: the default unless beaten by more than "
                                                  "the best candidate's standard error",
                "folds": self.folds, "block_m": self.block_m, "samples": self.samples,
                "candidates": [s.to_json() for s in self.scored]}


def fit_fold(candidate: Candidate, train: SampleSet, error_frame: str, cutoffs: dict):
    """The one place a cross-validation fit is made (the final model is built by the caller).

    Per-fold fits need no extras the final model carries (an error bound, say): switch them
    off here.
    """
    return build_model(candidate.method, train, error_frame=error_frame, bound=False, **cutoffs, **candidate.params)


def sample_scores(model, test: SampleSet) -> tuple[np.ndarray, np.ndarray]:
    """Position (mm) and orientation (deg) errors of ``model``'s corrections of ``test``, all of
    them (inside the model's support or not: a held-out cube is where a reading may fall)."""
    p, q = model.correct(test.tracker_position_m, test.tracker_quat_wxyz)
    return 1000 * position_error_m(p, test.truth_position_m), orientation_error_deg(q, test.truth_quat_wxyz)


def cross_validate(candidate: Candidate, samples: SampleSet, fold: np.ndarray, error_frame: str, cutoffs: dict,
                   on_fit: Callable[[str], None] | None = None) -> Scored:
    """``candidate`` fitted on all folds but one and scored on that one, for every fold."""
    start = time.perf_counter()
    k = int(fold.max()) + 1
    pos, ori = np.full(len(samples), np.nan), np.full(len(samples), np.nan)
    out = Scored(candidate)
    for f in range(k):
        test = fold == f
        try:
            model = fit_fold(candidate, samples.subset(~test), error_frame, cutoffs)
            pos[test], ori[test] = sample_scores(model, samples.subset(test))
        except (ValueError, np.linalg.LinAlgError) as exc:
            out.error = f"fold {f + 1}: {exc}"
        if on_fit:
            on_fit(candidate.name)
        if out.error:
            break
    out.seconds = time.perf_counter() - start
    if out.error is None and not (np.all(np.isfinite(pos)) and np.all(np.isfinite(ori))):
        out.error = "non-finite corrections on held-out samples"
    if out.error is None:
        per_sample = pos + MM_PER_DEG * ori
        out.fold_scores = [float(per_sample[fold == f].mean()) for f in range(k)]
        out.score, out.position_mm, out.orientation_deg = float(per_sample.mean()), float(pos.mean()), float(ori.mean())
        out.score_se = float(np.std(out.fold_scores, ddof=1) / math.sqrt(k))
    return out


def choose(scored: list[Scored]) -> tuple[Candidate, str]:
    """The one-standard-error rule over ``scored`` (the default first)."""
    default, ok = scored[0], [s for s in scored if s.error is None]
    if not ok:
        raise ValueError("every candidate failed: " + "; ".join(f"{s.candidate.name}: {s.error}" for s in scored))
    best = min(ok, key=lambda s: s.score)
    if default.error is not None:
        return best.candidate, f"the default failed ({default.error}); {best.candidate.name} scored best"
    if best is default:
        return default.candidate, "the default scored best"
    margin = default.score - best.score
    if margin > best.score_se:
        return best.candidate, (f"{best.candidate.name} beats the default by {margin:.3f}, more than its "
                                f"standard error {best.score_se:.3f}")
    return default.candidate, (f"{best.candidate.name} scored best but beats the default by only {margin:.3f}, "
                               f"within its standard error {best.score_se:.3f}: the default is kept")


def select_method(samples: SampleSet, table: dict, *, error_frame: str, cutoffs: dict,
                  grid: list[Candidate] | None = None, folds: int = FOLDS, block_m: float = BLOCK_M, seed: int = SEED,
                  on_fit: Callable[[str], None] | None = None) -> AutoSelection:
    """Cross-validate every candidate (default: :func:`candidates` of ``table``) on the quiet
    samples and choose by :func:`choose`. ``on_fit(name)`` is called after every fold fit
    (``folds × len(grid)`` calls), for a progress display. ValueError when there are too few
    samples or cubes for the folds, or every candidate fails."""
    grid = grid if grid is not None else candidates(table)
    quiet = samples.subset(samples.quiet_mask(**cutoffs))
    if len(quiet) < 2 * folds:
        raise ValueError(f"--method auto needs at least {2 * folds} quiet samples for {folds} folds "
                         f"({len(quiet)} passed the noise cut-offs)")
    fold = spatial_folds(quiet.tracker_position_m, folds, block_m, seed)
    scored = [cross_validate(c, quiet, fold, error_frame, cutoffs, on_fit) for c in grid]
    chosen, reason = choose(scored)
    return AutoSelection(chosen, scored, reason, folds, block_m, len(quiet))
