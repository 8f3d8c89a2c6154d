"""Journal → interchange CSV with the truth re-closed through other auxiliary transforms.

A freehand collection starts before its loop is known: its truth rows are the optical
marker's ``marker2tracker`` closed through the identity. Once ``arreg loop calibrate`` has
estimated ``receiver2tip`` (= ``receiver2marker``) and ``base2transmitter``
(= ``tracker2transmitter``), ``arreg collect export JOURNAL --aux AUX.json`` writes every
sample's truth as ``receiver2transmitter`` from the journalled raw rows; the tracker rows are
unchanged. The same works for a Faro journal re-closed with a better loop.
"""
from __future__ import annotations

import os

import numpy as np

from arreg.app.collection.export import ExportSummary
from arreg.app.collection.journal import Journal
from arreg.calib.importers.auxiliary_json import aux_to_json, load_auxiliary
from arreg.calib.readings_csv import Readings, write_readings


def export_reclosed(journal_path: str | os.PathLike, out_csv: str | os.PathLike, aux_path: str | os.PathLike,
                    kept_only: bool = False) -> ExportSummary:
    """As :func:`arreg.app.collection.export.export_journal`, truth closed through ``aux_path``."""
    aux = load_auxiliary(aux_path)
    with Journal.open(journal_path, writable=False) as journal:
        readings = journal.readings(kept_only=kept_only)
        records = [r for r in journal.samples() if r.kept or not kept_only]
    raw = np.concatenate([r.truth_raw for r in records]) if records else np.zeros((0, 8))
    pos, quat = aux.receiver2transmitter_pq(raw[:, 1:4], raw[:, 4:8])
    truth = readings.source == "truth"
    position, quaternion = readings.position_m.copy(), readings.quat_wxyz.copy()
    position[truth], quaternion[truth] = pos, quat
    transforms = aux_to_json(aux)
    comments = [*readings.comments, f"truth re-closed through {os.fspath(aux_path)}: receiver2tip "
                f"{transforms['receiver2tip']['position_m']}, base2transmitter {transforms['base2transmitter']['position_m']}"]
    write_readings(out_csv, Readings(readings.sample, readings.source, position, quaternion, comments))
    return ExportSummary(str(journal_path), str(out_csv), len(set(readings.sample.tolist())))
