"""Correct every tracker row of an interchange CSV with a model file."""
from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from arreg.calib.correction import load_model
from arreg.calib.correction.provenance import receiver_serial_mismatch
from arreg.calib.errors import InputError
from arreg.calib.readings_csv import Readings, read_readings, write_readings


@dataclass(frozen=True)
class CorrectedCsv:
    """What :func:`correct_csv` wrote; ``warnings`` (a receiver-serial mismatch) are for stderr."""

    output: str
    method: str
    tracker_rows: int
    truth_rows: int
    warnings: tuple[str, ...] = ()
    bound: dict | None = None  # with --uncertainty: median and max of the written 95 % bounds

    def to_json(self) -> dict:
        return {"output": self.output, "method": self.method, "tracker_rows": self.tracker_rows,
                "truth_rows": self.truth_rows, "warnings": list(self.warnings), "uncertainty": self.bound}

    def line(self) -> str:
        out = f"{self.output}: corrected {self.tracker_rows} tracker rows, {self.truth_rows} truth rows unchanged"
        if self.bound:
            b = self.bound
            out += (f"; 95 % bounds pos_err95_m, ori_err95_rad added (median {1000 * b['pos_median_m']:.2f} mm, "
                    f"{np.degrees(b['ori_median_rad']):.2f} deg)")
        return out


NO_BOUND = "no error bound; rebuild it with 'arreg lut build'"


def correct_csv(model_file: str | os.PathLike, input_csv: str | os.PathLike,
                output: str | os.PathLike, uncertainty: bool = False) -> CorrectedCsv:
    """Write ``input_csv`` to ``output`` with its tracker rows corrected by the model; truth
    rows, sample ids and comments pass through, plus a ``corrected_by`` comment.

    ``uncertainty``: add the columns ``pos_err95_m`` and ``ori_err95_rad``, the model's 95 %
    bounds at each tracker row's measured pose (empty on truth rows). InputError naming the
    model file, before anything is written, when the model has no bound.
    """
    model = load_model(model_file)
    if uncertainty and model.bound is None:
        raise InputError(model_file, None, NO_BOUND)
    readings = read_readings(input_csv)
    warning = receiver_serial_mismatch(model.metadata, readings, input_csv)
    tracker = readings.source == "tracker"
    pos, quat = readings.position_m.copy(), readings.quat_wxyz.copy()
    extra, bound = {}, None
    if uncertainty:
        extra = {"pos_err95_m": np.full(len(readings), np.nan), "ori_err95_rad": np.full(len(readings), np.nan)}
    if tracker.any():
        if uncertainty:
            pos[tracker], quat[tracker], extra["pos_err95_m"][tracker], extra["ori_err95_rad"][tracker] = \
                model.correct_with_bound(pos[tracker], quat[tracker])
        else:
            pos[tracker], quat[tracker] = model.correct(pos[tracker], quat[tracker])
    if uncertainty:
        b, o = extra["pos_err95_m"][tracker], extra["ori_err95_rad"][tracker]
        bound = {"pos_median_m": float(np.median(b)) if len(b) else float("nan"),
                 "pos_max_m": float(np.max(b)) if len(b) else float("nan"),
                 "ori_median_rad": float(np.median(o)) if len(o) else float("nan"),
                 "ori_max_rad": float(np.max(o)) if len(o) else float("nan")}
    corrected = Readings(readings.sample, readings.source, pos, quat, readings.comments, extra)
    write_readings(output, corrected,
                   readings.comments + [f"corrected_by: {model.method} ({os.fspath(model_file)})"])
    return CorrectedCsv(os.fspath(output), model.method, int(tracker.sum()), int((~tracker).sum()),
                        (warning,) if warning else (), bound)
