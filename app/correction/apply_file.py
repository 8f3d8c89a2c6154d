"""Correct every tracker row of an interchange CSV with a model file."""
from __future__ import annotations

import os
from dataclasses import dataclass

from arreg.calib.correction import load_model
from arreg.calib.correction.provenance import receiver_serial_mismatch
from arreg.calib.readings_csv import Readings, read_readings, write_readings


@dataclass(frozen=True)
class CorrectedCsv:
    """What :func:`correct_csv` wrote; ``warnings`` (a receiver-serial mismatch) are for stderr."""

    output: str
    method: str
    tracker_rows: int
    truth_rows: int
    warnings: tuple[str, ...] = ()

    def to_json(self) -> dict:
        return {"output": self.output, "method": self.method, "tracker_rows": self.tracker_rows,
                "truth_rows": self.truth_rows, "warnings": list(self.warnings)}

    def line(self) -> str:
        return f"{self.output}: corrected {self.tracker_rows} tracker rows, {self.truth_rows} truth rows unchanged"


def correct_csv(model_file: str | os.PathLike, input_csv: str | os.PathLike,
                output: str | os.PathLike) -> CorrectedCsv:
    """Write ``input_csv`` to ``output`` with its tracker rows corrected by the model; truth
    rows, sample ids and comments pass through, plus a ``corrected_by`` comment."""
    model = load_model(model_file)
    readings = read_readings(input_csv)
    warning = receiver_serial_mismatch(model.metadata, readings, input_csv)
    tracker = readings.source == "tracker"
    pos, quat = readings.position_m.copy(), readings.quat_wxyz.copy()
    if tracker.any():
        pos[tracker], quat[tracker] = model.correct(pos[tracker], quat[tracker])
    corrected = Readings(readings.sample, readings.source, pos, quat, readings.comments)
    write_readings(output, corrected,
                   readings.comments + [f"corrected_by: {model.method} ({os.fspath(model_file)})"])
    return CorrectedCsv(os.fspath(output), model.method, int(tracker.sum()), int((~tracker).sum()),
                        (warning,) if warning else ())
