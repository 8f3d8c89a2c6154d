"""The orientation studies as ``arreg orientation study|compare|budget`` run them: settings in, a result out.

Each function collects what its study needs on the simulated labs and runs it with
:mod:`arreg.app.studies.orientation_dependence`; each result has ``to_json()`` (the document the
command prints with ``--json``) and, where the command writes files, ``save(out_dir)``.
Training sessions use seed ``2 seed + 1`` and test sessions ``2 seed + 2``, so the two are
independent and a run is reproduced by its seed.

``compare`` and ``budget`` run on a *split* (:data:`SPLITS`): ``random`` — training and test
sessions draw the operator's orientations alike — or ``orientation`` — training only within
``train_region`` (default :data:`DEFAULT_TRAIN_REGION`) and testing only at least
:data:`SPLIT_GAP_DEG` beyond it, so every test orientation is at least that far from every
training one, at every position (:func:`split_regions`). Why 70°: see
``benchmarks/RESULTS.md`` (orientation split).
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from arreg.app.studies import orientation_dependence as st
from arreg.app.studies import orientation_plots as plots
from arreg.calib.json_output import write_json

if TYPE_CHECKING:
    from arreg.tracking.sim.lab import Lab

SPLITS = ("random", "orientation")
# The human profile holds the receiver level and turns it freely in azimuth: within 70 deg of
# level lie 33 % of its orientations (about a 140 deg sector of azimuth), at 110 deg or more 41 %
# (the opposite sector): both sides well sampled, and the test side is what the operator held
# with his back turned, the orientations a one-sided collection misses.
DEFAULT_TRAIN_REGION = "level:70"
SPLIT_GAP_DEG = 40.0  # the issue's: test at least 40 deg from every training orientation


def split_regions(split: str, train_region: str = DEFAULT_TRAIN_REGION):
    """The training and test :class:`~arreg.tracking.sim.orientation_region.OrientationRegion`
    of ``split`` (None: unrestricted): ``orientation`` tests at least :data:`SPLIT_GAP_DEG` beyond
    the (inside) ``train_region``."""
    if split not in SPLITS:
        raise ValueError(f"split must be one of {', '.join(SPLITS)}, got {split!r}")
    if split == "random":
        return None, None
    from arreg.tracking.sim.orientation_region import OrientationRegion

    train = OrientationRegion.parse(train_region)
    if train.outside:
        raise ValueError(f"the training region must be a ball (CENTER:RADIUS), got {train_region!r}")
    return train, train.complement(SPLIT_GAP_DEG)


def _regions_json(train_region, test_region) -> dict:
    return {"train_region": None if train_region is None else train_region.to_json(),
            "test_region": None if test_region is None else test_region.to_json()}


@dataclass(frozen=True)
class PositionSweeps:
    """The §4.7 sweep at several positions of one lab (one orientation grid for all)."""

    lab: Lab
    studies: list[st.PositionStudy]

    @property
    def orientations(self) -> int:
        return len(self.studies[0].angles_deg)

    def to_json(self) -> dict:
        return {"lab": self.lab.name, "receiver_serial": self.lab.receiver_serial,
                "positions": [s.stats for s in self.studies]}

    def save(self, out_dir: str | os.PathLike) -> list[Path]:
        """``study.json``, an error map per position and the error-vs-angles plot; the paths written."""
        out = Path(out_dir)
        write_json(out / "study.json", self.to_json())
        return [out / "study.json", *plots.plot_error_maps(self.studies, out), plots.plot_error_vs_angles(self.studies, out)]


def sweep_positions(lab: Lab, per_axis: int = 2, az_step_deg: float = 20.0, el_step_deg: float = 20.0,
                    rolls_deg=(-40.0, 0.0, 40.0), seed: int = 0) -> PositionSweeps:
    """The sweep (:func:`~arreg.app.studies.orientation_dependence.orientation_grid`) at the
    volume's centre and a ``per_axis``³ grid at its quartiles."""
    angles = st.orientation_grid(az_step_deg, el_step_deg, rolls_deg=rolls_deg)
    return PositionSweeps(lab, st.fixed_position_study(lab, st.study_positions(lab, per_axis), angles, seed=seed))


@dataclass(frozen=True)
class MethodComparison:
    """Every method built on one lab's samples and scored on another's (or the same lab's) independent ones."""

    train_lab: str
    train_receiver: str
    test_lab: str
    test_receiver: str
    train_samples: int
    source: str
    rows: list[dict]  # lut first, then the methods (see compare_methods)
    split: str = "random"
    regions: dict | None = None  # train_region / test_region as JSON (None: unrestricted)

    @property
    def receiver_mismatch(self) -> bool:
        """The models were built for another receiver than the test samples'."""
        return self.test_receiver != self.train_receiver

    def to_json(self) -> dict:
        return {"split": self.split, "train_lab": self.train_lab, "test_lab": self.test_lab,
                "train_samples": self.train_samples, "source": self.source,
                "receiver_mismatch": self.receiver_mismatch, **(self.regions or _regions_json(None, None)),
                "methods": self.rows}


def compare_on_test_lab(lab: Lab, test_lab: Lab, train_n: int, test_n: int, methods: list[str], seed: int = 0,
                        source: str = "operator", split: str = "random",
                        train_region: str = DEFAULT_TRAIN_REGION) -> MethodComparison:
    """``lut`` and ``methods`` built on ``train_n`` samples of ``lab``, scored on ``test_n`` of
    ``test_lab`` (:func:`~arreg.app.studies.orientation_dependence.compare_methods`), on ``split``
    (:func:`split_regions`)."""
    train_r, test_r = split_regions(split, train_region)
    train = st.collected_samples(lab, train_n, 2 * seed + 1, source, train_r)
    test = st.collected_samples(test_lab, test_n, 2 * seed + 2, source, test_r)
    rows = st.compare_methods(train, test, methods, provenance={"lab": lab.name, "receiver_serial": lab.receiver_serial})
    return MethodComparison(lab.name, lab.receiver_serial, test_lab.name, test_lab.receiver_serial, train_n, source,
                            rows, split, _regions_json(train_r, test_r))


@dataclass(frozen=True)
class SplitComparison:
    """:func:`compare_on_test_lab` on each of several splits, side by side."""

    comparisons: list[MethodComparison]

    def to_json(self) -> dict:
        return {"splits": {c.split: c.to_json() for c in self.comparisons}}


def compare_splits(lab: Lab, test_lab: Lab, train_n: int, test_n: int, methods: list[str], seed: int = 0,
                   source: str = "operator", splits=SPLITS, train_region: str = DEFAULT_TRAIN_REGION,
                   on_split=None) -> SplitComparison:
    """:func:`compare_on_test_lab` on every split in ``splits`` (``on_split(name)`` before each)."""
    out = []
    for split in splits:
        if on_split is not None:
            on_split(split)
        out.append(compare_on_test_lab(lab, test_lab, train_n, test_n, methods, seed, source, split, train_region))
    return SplitComparison(out)


@dataclass(frozen=True)
class SampleBudget:
    """Error after correction against the number of collection samples, and what each method needs
    to match the paper's table (``lut`` at the largest budget up to the paper's 12801 samples)."""

    lab: str
    source: str
    budgets: list[int]
    rows: list[dict]
    reference: dict | None  # the lut row matched against (None without lut among the methods)
    samples_to_match: dict[str, int | None]  # method -> smallest budget matching it (None: none does)
    split: str = "random"
    regions: dict | None = None  # train_region / test_region as JSON (None: unrestricted)
    samples_to_beat: dict[str, int | None] | None = None  # method -> smallest budget at most lut's error
    # in position and orientation, lut built from the paper's budget, scored on the same samples

    def to_json(self) -> dict:
        ref = self.reference
        return {"split": self.split, **(self.regions or _regions_json(None, None)),
                "lab": self.lab, "source": self.source, "budgets": self.budgets, "rows": self.rows,
                "paper_6d_samples": st.PAPER_6D_FACTOR * st.PAPER_SAMPLES,
                "samples_to_match_lut_orientation": {"lut_samples": ref["samples"] if ref else None,
                                                     "lut_orientation_deg": ref["orientation_deg"] if ref else None,
                                                     "by_method": self.samples_to_match},
                "samples_to_beat_lut_in_both": {"lut_samples": ref["samples"] if ref else None,
                                                "by_method": self.samples_to_beat or {}}}

    def save(self, out_dir: str | os.PathLike) -> list[Path]:
        """``budget.json`` and ``sample_budget.png``; the paths written."""
        out = Path(out_dir)
        write_json(out / "budget.json", self.to_json())
        return [out / "budget.json", plots.plot_budget(self.rows, out, self.reference, self.split)]


def sample_budget(lab: Lab, budgets: list[int], test_n: int, methods: list[str], seed: int = 0,
                  source: str = "operator", on_step=None, split: str = "random",
                  train_region: str = DEFAULT_TRAIN_REGION) -> SampleBudget:
    """Each method built on the first N samples of one session for each N in ``budgets``, scored on
    ``test_n`` independent samples (:func:`~arreg.app.studies.orientation_dependence.budget_curve`;
    ``on_step()`` after each model), on ``split`` (:func:`split_regions`). The reference is ``lut``
    at the largest budget up to the paper's 12801."""
    budgets = sorted(set(budgets))
    train_r, test_r = split_regions(split, train_region)
    train = st.collected_samples(lab, budgets[-1], 2 * seed + 1, source, train_r)
    test = st.collected_samples(lab, test_n, 2 * seed + 2, source, test_r)
    paper_budget = max([n for n in budgets if n <= st.PAPER_SAMPLES], default=budgets[0])
    with_lut = "lut" in methods
    rows = st.budget_curve(train, test, budgets, methods, on_step=on_step,
                           reference_samples=paper_budget if with_lut else None)
    ref = next((r for r in rows if r["method"] == "lut" and r["samples"] == paper_budget), None)
    matches = {} if ref is None else {m: st.samples_to_match(rows, m, ref["orientation_deg"]) for m in methods}
    beats = {} if ref is None else {m: st.samples_to_beat(rows, m) for m in methods}
    return SampleBudget(lab.name, source, budgets, rows, ref, matches, split, _regions_json(train_r, test_r), beats)
