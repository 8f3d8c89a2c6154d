"""Collection speed: samples per second through the FOB protocol into the SQLite journal.

Ours: the simulated operator measures a chunk of samples' FOB readings in one batched lab
call and the in-process emulator reports them record by record (``QueuedPoseSource``).
Baseline, same run, same driver, emulator, journal: one lab measurement per POINT, as a
pushed-pose source does. Both take 11 FOB + 3 truth readings per sample.
"""
from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from arreg.app.collection.collector import CutOffs, collect
from arreg.app.collection.journal import Journal
from arreg.app.collection.session import open_session
from arreg.app.collection.sim_placement import SimOperator
from benchmarks.timing import median_seconds

SAMPLES = 150
PAPER_SAMPLES = 12801


class PerReadingOperator(SimOperator):
    """Baseline: every FOB reading is its own lab measurement (one pose per solver call)."""

    def _measure(self, session) -> list[tuple]:
        s, t = session.tracker_position_m.shape[:2]
        pos, quat = np.empty((s, t, 3)), np.empty((s, t, 4))
        for i in range(s):
            for j in range(t):
                p, q = self.lab.measure_from_normals(session.tracker_position_m[i, j][None],
                                                     session.tracker_quat_wxyz[i, j][None],
                                                     session.tracker_normals[i, j][None], quantize=False)
                pos[i, j], quat[i, j] = p[0], q[0]
        return [(pos[i], quat[i], session.truth_position_m[i], session.truth_quat_wxyz[i], session.truth_normals[i])
                for i in range(s)]


def _run(per_reading: bool, folder: Path, tag: list[int]) -> None:
    session = open_session("sim://unc-lab", None, 1, 11, 3, SAMPLES, CutOffs())
    if per_reading:
        op = session.operator
        session.operator = PerReadingOperator(op.lab, op.seed, 11, 3, op.source, op.truth, SAMPLES)
    tag[0] += 1
    with Journal.create(folder / f"j{tag[0]}.sqlite", session.meta, SAMPLES) as journal:
        collect(journal, session.fob, session.truth, range(SAMPLES), 11, 3, session.operator)
    session.close()


def main() -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        folder, tag = Path(tmp), [0]
        base = median_seconds(lambda: _run(True, folder, tag), repeats=3)
        ours = median_seconds(lambda: _run(False, folder, tag), repeats=3)
    rows = {"baseline_per_reading_samples_per_s": SAMPLES / base, "batched_samples_per_s": SAMPLES / ours,
            "speedup": base / ours, "paper_session_minutes": PAPER_SAMPLES * ours / SAMPLES / 60,
            "paper_session_minutes_baseline": PAPER_SAMPLES * base / SAMPLES / 60}
    print(f"{'collection (11 FOB + 3 truth per sample, journalled)':52s} {'samples/s':>10s} {'12801 samples':>14s}")
    print(f"{'baseline: one lab measurement per POINT':52s} {rows['baseline_per_reading_samples_per_s']:10.1f} "
          f"{rows['paper_session_minutes_baseline']:11.1f} min")
    print(f"{'ours: chunk-batched measurement, queued records':52s} {rows['batched_samples_per_s']:10.1f} "
          f"{rows['paper_session_minutes']:11.1f} min")
    print(f"speed-up {rows['speedup']:.2f}x (median of 3 runs of {SAMPLES} samples)")
    return rows


if __name__ == "__main__":
    main()
