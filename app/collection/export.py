"""Journal → interchange CSV (truth already closed into the transmitter frame)."""
from __future__ import annotations

import os

from arreg.calib.readings_csv import write_readings
from arreg.app.collection.journal import Journal


def export_journal(journal_path: str | os.PathLike, out_csv: str | os.PathLike, kept_only: bool = False) -> int:
    """Write every committed sample (or only the quiet ones) atomically; returns the sample count."""
    with Journal.open(journal_path, writable=False) as journal:
        readings = journal.readings(kept_only=kept_only)
    write_readings(out_csv, readings)
    return len(set(readings.sample.tolist()))
