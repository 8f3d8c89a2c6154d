"""Journal → interchange CSV (truth already closed into the transmitter frame): ``arreg collect export``."""
from __future__ import annotations

import os
from dataclasses import asdict, dataclass

from arreg.calib.readings_csv import write_readings
from arreg.app.collection.journal import Journal


@dataclass(frozen=True)
class ExportSummary:
    journal: str
    output: str
    samples: int  # samples written

    def to_json(self) -> dict:
        return asdict(self)

    def line(self) -> str:
        """The one-line summary ``arreg collect export`` prints."""
        return f"wrote {self.samples} samples to {self.output}"


def export_journal(journal_path: str | os.PathLike, out_csv: str | os.PathLike,
                   kept_only: bool = False) -> ExportSummary:
    """Write every committed sample (or only the quiet ones) atomically."""
    with Journal.open(journal_path, writable=False) as journal:
        readings = journal.readings(kept_only=kept_only)
    write_readings(out_csv, readings)
    return ExportSummary(str(journal_path), str(out_csv), len(set(readings.sample.tolist())))
