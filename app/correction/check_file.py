"""``arreg lut check``: a model file's drift check on the fresh paired readings of an interchange CSV."""
from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from arreg.calib.correction import load_model
from arreg.calib.correction.drift_check import MIN_READINGS, RECALIBRATE, DriftCheck, check_drift
from arreg.calib.correction.provenance import receiver_serial_mismatch
from arreg.calib.errors import InputError
from arreg.calib.readings_csv import read_readings
from arreg.calib.samples import summarize_samples

#: readings a session needs to catch a 2 mm change in >= 90 % of sessions (simulated lab: 93.0 % with 30, 86.0 % with 20)
RECOMMENDED_READINGS = 30

EXIT_VALID, EXIT_RECALIBRATE = 0, 3


@dataclass(frozen=True)
class CheckResult:
    """What ``arreg lut check`` found: the check on the usable readings and what was left out."""

    model_file: str
    readings_csv: str
    check: DriftCheck
    samples: int
    noisy: int  # inside the table but failing the paper's noise cut-offs: not used
    outside: int  # outside the model's table (noisy or not): not used
    warnings: tuple[str, ...] = ()

    @property
    def exit_code(self) -> int:
        return EXIT_RECALIBRATE if self.check.verdict == RECALIBRATE else EXIT_VALID

    def to_json(self) -> dict:
        c = self.check
        return {"verdict": c.verdict, "exit_code": self.exit_code, "model": self.model_file,
                "readings": self.readings_csv, "samples": self.samples, "used": c.n, "noisy": self.noisy,
                "outside": self.outside, "alpha": c.alpha, "reasons": c.reasons,
                "mean_statistic": c.mean_statistic, "mean_threshold": c.mean_threshold,
                "exceedances": c.exceedances, "exceedance_threshold": c.exceedance_threshold,
                "max_statistic": c.max_statistic, "max_threshold": c.max_threshold,
                "mean_residual_m": c.mean_residual_m.tolist(), "moved_region": c.moved_region(),
                "per_reading": [{"sample_id": int(i), "position_m": p.tolist(), "residual_m": float(np.linalg.norm(r)),
                                 "bound_m": float(b)}
                                for i, p, r, b in zip(c.sample_id, c.position_m, c.residual_m, c.bound_m)]}

    def lines(self) -> list[str]:
        c = self.check
        mm = 1e3 * c.mean_residual_m
        out = [f"{c.verdict}: {c.n} readings of {self.readings_csv} checked against {self.model_file} "
               f"({self.outside} outside the table and {self.noisy} noisy not used)",
               f"mean normalised residual: T = {c.mean_statistic:.2f} (threshold {c.mean_threshold:.2f}); "
               f"mean residual ({mm[0]:.2f}, {mm[1]:.2f}, {mm[2]:.2f}) mm",
               f"readings beyond their 95 % bound: {c.exceedances} (threshold {c.exceedance_threshold}); "
               f"largest residual over its bound scale: {c.max_statistic:.2f} (threshold {c.max_threshold:.2f}); "
               f"false-alarm rate <= {100 * c.alpha:.0f} %"]
        region = c.moved_region()
        if region is not None:
            lo, hi = 1e3 * np.array(region["box_min_m"]), 1e3 * np.array(region["box_max_m"])
            centroid = 1e3 * np.array(region["centroid_m"])
            out.append(f"beyond their bound: samples {', '.join(map(str, region['sample_ids']))}; centroid "
                       f"({centroid[0]:.0f}, {centroid[1]:.0f}, {centroid[2]:.0f}) mm, box "
                       f"({lo[0]:.0f}..{hi[0]:.0f}, {lo[1]:.0f}..{hi[1]:.0f}, {lo[2]:.0f}..{hi[2]:.0f}) mm")
        if c.reasons:
            out.append(f"recalibrate because of the {' and the '.join(c.reasons)}: run 'arreg lut build' on a new collection")
        elif c.n < RECOMMENDED_READINGS:
            out.append(f"note: 20 readings catch a change of 2 mm on average in 86 % of sessions on the simulated "
                       f"lab; {RECOMMENDED_READINGS} or more in 93 % (benchmarks/RESULTS.md, Drift check)")
        return out


def check_csv(model_file: str | os.PathLike, readings_csv: str | os.PathLike) -> CheckResult:
    """The drift check of ``model_file`` on the quiet readings of ``readings_csv`` inside its table."""
    model = load_model(model_file)
    if model.bound is None:
        raise InputError(model_file, None, "model has no error bound for the drift check: rebuild it with 'arreg lut build'")
    readings = read_readings(readings_csv)
    warning = receiver_serial_mismatch(model.metadata, readings, readings_csv)
    samples = summarize_samples(readings, os.fspath(readings_csv))
    quiet = samples.quiet_mask()
    inside = model.inside(samples.tracker_position_m)
    used = samples.subset(quiet & inside)
    if len(used) < MIN_READINGS:
        raise InputError(readings_csv, None, f"{len(used)} usable readings ({int(np.sum(~inside))} outside "
                                             f"the table, {int(np.sum(inside & ~quiet))} noisy); the drift check "
                                             f"needs at least {MIN_READINGS}")
    check = check_drift(model, used.tracker_position_m, used.tracker_quat_wxyz, used.truth_position_m, used.sample_id)
    return CheckResult(os.fspath(model_file), os.fspath(readings_csv), check, len(samples),
                       int(np.sum(inside & ~quiet)), int(np.sum(~inside)), (warning,) if warning else ())
