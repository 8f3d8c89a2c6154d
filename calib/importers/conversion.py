"""Another tool's recording to an interchange CSV, and what was converted.

What ``arreg import unc|ndi`` runs: read the recording (closing the truth readings through
the auxiliary transforms), write the interchange CSV atomically, count what it holds.
"""
from __future__ import annotations

import os
from dataclasses import dataclass

from arreg.calib.auxiliary import AuxiliaryTransforms
from arreg.calib.importers.auxiliary_json import load_auxiliary
from arreg.calib.importers.ndi import read_ndi_tsv
from arreg.calib.importers.unc import read_unc
from arreg.calib.readings_csv import Readings, write_readings


@dataclass(frozen=True)
class ImportedRecording:
    """One converted recording."""

    input: str
    output: str
    format: str  # "unc-magtrack" or "ndi-track-tsv"
    samples: int
    tracker_rows: int
    truth_rows: int

    def to_json(self) -> dict:
        """The JSON form (``arreg import ... --json``)."""
        return {"input": self.input, "output": self.output, "format": self.format, "samples": self.samples,
                "tracker_rows": self.tracker_rows, "truth_rows": self.truth_rows}

    def line(self) -> str:
        return (f"wrote {self.samples} samples ({self.tracker_rows} tracker, {self.truth_rows} truth rows) "
                f"to {self.output}")


def _write(input_path, output, readings: Readings, kind: str) -> ImportedRecording:
    write_readings(output, readings)
    return ImportedRecording(os.fspath(input_path), os.fspath(output), kind, len(set(readings.sample.tolist())),
                             int((readings.source == "tracker").sum()), int((readings.source == "truth").sum()))


def import_unc(input_path: str | os.PathLike, aux_json: str | os.PathLike, output: str | os.PathLike,
               tracker_readings: int = 11, truth_readings: int = 3) -> ImportedRecording:
    """A UNC MagTrack binary (``tracker_readings`` FOB + ``truth_readings`` Faro readings per
    sample) to ``output``; the Faro readings are closed with the auxiliary transforms JSON."""
    readings, _ = read_unc(input_path, load_auxiliary(aux_json), tracker_readings, truth_readings)
    return _write(input_path, output, readings, "unc-magtrack")


def import_ndi(input_path: str | os.PathLike, output: str | os.PathLike, tracker_port: int = 1, truth_port: int = 2,
               aux_json: str | os.PathLike | None = None, rows_per_sample: int = 1) -> ImportedRecording:
    """An NDI Track TSV export to ``output``: one port is the tracker, another the truth
    (closed with the auxiliary transforms JSON, identity without one); ``rows_per_sample``
    consecutive rows make one sample."""
    aux = load_auxiliary(aux_json) if aux_json else AuxiliaryTransforms.identity()
    readings = read_ndi_tsv(input_path, tracker_port, truth_port, aux, rows_per_sample)
    return _write(input_path, output, readings, "ndi-track-tsv")
