"""The calibration half of the report: every model in ``correction/`` on the run's sample sets.

Everything is recomputed from primary files (model files and interchange CSVs), so a
report can be made of any run directory, and a wrong number cannot hide in a cached
summary. The held-out samples are the pooled independent test sets, restricted to those
inside the paper's LUT so every method is scored on the same samples (paper §4.4).
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields
from pathlib import Path

import numpy as np

from arreg.calib import rotations as rot
from arreg.calib.correction import CorrectionModel, load_model
from arreg.calib.correction.evaluate import evaluate, reduction_percent, summary
from arreg.calib.metrics import orientation_error_deg, position_error_m
from arreg.calib.readings_csv import read_readings
from arreg.calib.samples import SampleSet, summarize_samples
from arreg.app.report.layout import OUTDOORS, TEST_SETS, RunLayout
from arreg.app.report.paper import PAPER

REFERENCE_METHOD = "lut"
OUTDOOR_RANGE_M = 1.0  # the paper's outdoor set: points less than one metre from the transmitter


@dataclass
class SampleErrors:
    """Per-sample errors of a set before and after one correction (all arrays shape (S,)).

    ``distance_m`` is the true receiver's distance from the transmitter (the paper's x axis);
    ``azimuth_deg``/``elevation_deg`` the measured orientation (FOB ZYX angles).
    """

    distance_m: np.ndarray
    pos_before_mm: np.ndarray
    pos_after_mm: np.ndarray
    ori_before_deg: np.ndarray
    ori_after_deg: np.ndarray
    azimuth_deg: np.ndarray
    elevation_deg: np.ndarray


@dataclass
class CalibrationData:
    """What the calibration sections need, loaded once. Missing inputs are ``None``/empty."""

    training: SampleSet | None = None
    models: dict[str, CorrectionModel] = field(default_factory=dict)
    tests: dict[str, SampleSet] = field(default_factory=dict)
    outdoors: SampleSet | None = None
    inputs: list[Path] = field(default_factory=list)  # files read, for provenance

    @property
    def reference(self) -> CorrectionModel | None:
        return self.models.get(REFERENCE_METHOD)

    def held_out(self) -> SampleSet | None:
        """The pooled independent test sets inside the reference table (all samples if no LUT)."""
        if not self.tests:
            return None
        pooled = concat(list(self.tests.values()))
        quiet = pooled.subset(pooled.quiet_mask())
        ref = self.reference
        return quiet if ref is None else quiet.subset(ref.inside(quiet.tracker_position_m))


def concat(sets: list[SampleSet]) -> SampleSet:
    """Samples of several sets as one (ids are kept as they are; they may repeat)."""
    return SampleSet(**{f.name: np.concatenate([getattr(s, f.name) for s in sets]) for f in fields(SampleSet)})


def _samples(path: Path, data: CalibrationData) -> SampleSet | None:
    if not path.is_file():
        return None
    data.inputs.append(path)
    return summarize_samples(read_readings(path), str(path))


def load_calibration(layout: RunLayout) -> CalibrationData:
    """Read the training samples, every model and the test sets that exist (InputError if corrupt)."""
    data = CalibrationData()
    data.training = _samples(layout.samples_csv, data)
    for name, path in layout.models().items():
        data.models[name] = load_model(path)
        data.inputs.append(path)
    for name in TEST_SETS:
        s = _samples(layout.test_set(name), data)
        if s is not None:
            data.tests[name] = s
    data.outdoors = _samples(layout.test_set(OUTDOORS), data)
    return data


def sample_errors(model: CorrectionModel, samples: SampleSet) -> SampleErrors:
    """Per-sample position (mm) and orientation (deg) error before and after ``model``."""
    p, q = model.correct(samples.tracker_position_m, samples.tracker_quat_wxyz)
    angles = np.degrees(rot.euler_zyx_from_quat(samples.tracker_quat_wxyz))
    return SampleErrors(
        distance_m=np.linalg.norm(samples.truth_position_m, axis=1),
        pos_before_mm=1000 * position_error_m(samples.tracker_position_m, samples.truth_position_m),
        pos_after_mm=1000 * position_error_m(p, samples.truth_position_m),
        ori_before_deg=orientation_error_deg(samples.tracker_quat_wxyz, samples.truth_quat_wxyz),
        ori_after_deg=orientation_error_deg(q, samples.truth_quat_wxyz),
        azimuth_deg=angles[:, 0], elevation_deg=angles[:, 1])


def dependent_samples(data: CalibrationData) -> SampleSet | None:
    """The table's own quiet samples inside it (paper §4.3's sanity check)."""
    ref, train = data.reference, data.training
    if ref is None or train is None:
        return None
    quiet = train.subset(train.quiet_mask())
    return quiet.subset(ref.inside(quiet.tracker_position_m))


def _scored(model: CorrectionModel, samples: SampleSet, paper: dict | None) -> dict:
    result = evaluate(model, samples, include_outside=True)
    result["reduction_percent"] = {"position": reduction_percent(result, "position_mm"),
                                   "orientation": reduction_percent(result, "orientation_deg")}
    if paper is not None:
        result["paper"] = paper
    return result


def outdoor_metrics(outdoors: SampleSet) -> dict:
    """Uncorrected error of the outdoor set within the paper's range of the transmitter (§4.5)."""
    quiet = outdoors.subset(outdoors.quiet_mask())
    near = quiet.subset(np.linalg.norm(quiet.truth_position_m, axis=1) < OUTDOOR_RANGE_M)
    pos = 1000 * position_error_m(near.tracker_position_m, near.truth_position_m)
    ori = orientation_error_deg(near.tracker_quat_wxyz, near.truth_quat_wxyz)
    return {"samples": len(near), "range_m": OUTDOOR_RANGE_M, "position_mm": {"before": summary(pos)},
            "orientation_deg": {"before": summary(ori)}, "paper": PAPER["outdoors"]}


def collection_metrics(training: SampleSet) -> dict:
    rejected = int((~training.quiet_mask()).sum())
    return {"samples": len(training), "kept": len(training) - rejected, "rejected": rejected,
            "paper": PAPER["collection"]}


def calibration_metrics(data: CalibrationData) -> dict:
    """The ``calibration``, ``dependent``, ``outdoors``, ``methods``, ``table_resolution`` and
    ``collection`` entries of metrics.json (absent when their inputs are)."""
    out: dict = {}
    ref, held = data.reference, data.held_out()
    if data.training is not None:
        out["collection"] = collection_metrics(data.training)
    if ref is not None and held is not None and len(held):
        out["calibration"] = {"method": REFERENCE_METHOD, "test_sets": sorted(data.tests),
                              **_scored(ref, held, PAPER["independent"])}
    dependent = dependent_samples(data)
    if dependent is not None and len(dependent):
        out["dependent"] = {"method": REFERENCE_METHOD, **_scored(ref, dependent, PAPER["dependent"])}
    if data.outdoors is not None:
        out["outdoors"] = outdoor_metrics(data.outdoors)
        if "calibration" in out:
            lab_after = out["calibration"]["position_mm"]["after"]["mean"]
            out["outdoors"]["corrected_lab_better_than_outdoors"] = bool(
                lab_after < out["outdoors"]["position_mm"]["before"]["mean"])
    if held is not None and len(held):
        out["methods"] = {name: _scored(m, held, None) for name, m in data.models.items()}
    if ref is not None and hasattr(ref, "valid"):
        from arreg.calib.correction.resolution import table_resolution_error
        try:
            out["table_resolution"] = table_resolution_error(ref)
        except ValueError as exc:  # a tiny table (e.g. a quick run) has no interior points
            out["table_resolution"] = {"unavailable": str(exc)}
    return out
