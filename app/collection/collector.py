"""The collection loop: per sample, N FOB readings and M truth readings, committed at once.

Sample ``k`` is: the operator puts the receiver there (:meth:`prepare`, a no-op for a real
person), ``n_tracker`` POINTs through the FOB driver, ``n_truth`` truth readings closed into
the transmitter frame, the paper's noise metrics (§3.2), then one journal transaction.
Nothing about sample ``k`` depends on the samples before it, so a resumed session ends
with the same journal as an uninterrupted one.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, Iterable, Protocol

import numpy as np

from arreg.calib.metrics import orientation_noise, position_noise_m
from arreg.calib.samples import MAX_NOISE_ORI, MAX_NOISE_POS_M, TRUTH_MAX_NOISE_ORI, TRUTH_MAX_NOISE_POS_M
from arreg.app.collection.journal import Journal, SampleRecord
from arreg.tracking.readings import TrackerReadings
from arreg.tracking.truth import TruthTracker


class Operator(Protocol):
    """Whoever puts the receiver where sample ``k`` is (the simulated operator, a replayed schedule)."""

    def order(self, todo: list[int]) -> list[int]:
        """The samples ``todo`` in the order this operator takes them."""
        ...

    def prepare(self, k: int) -> bool:
        """Bring the receiver to sample ``k``; False when it cannot be placed (the sample is skipped)."""
        ...


@dataclass(frozen=True)
class CutOffs:
    """Noise cut-offs deciding kept/rejected (the paper's §3.2 defaults)."""

    max_noise_pos_m: float = MAX_NOISE_POS_M
    max_noise_ori: float = MAX_NOISE_ORI
    truth_max_noise_pos_m: float = TRUTH_MAX_NOISE_POS_M
    truth_max_noise_ori: float = TRUTH_MAX_NOISE_ORI

    def keep(self, noise: tuple[float, float, float, float]) -> bool:
        limits = (self.max_noise_pos_m, self.max_noise_ori, self.truth_max_noise_pos_m, self.truth_max_noise_ori)
        return all(v <= lim for v, lim in zip(noise, limits))


@dataclass
class Progress:
    """Running counts for the progress display."""

    kept: int = 0
    rejected: int = 0
    started_s: float = 0.0
    done_this_run: int = 0
    skipped: int = 0
    last: SampleRecord | None = None

    def rate(self) -> float:
        elapsed = time.monotonic() - self.started_s
        return self.done_this_run / elapsed if elapsed > 0 else 0.0

    def status(self) -> str:
        text = f"kept {self.kept} rejected {self.rejected} · {self.rate():.1f}/s"
        if self.skipped:
            text += f" · {self.skipped} unplaceable"
        if self.last is not None:
            text += f" · last noise {1000 * self.last.noise[0]:.1f} mm / {self.last.noise[1]:.3f}"
        return text


def take_sample(k: int, fob, truth: TruthTracker, n_tracker: int, n_truth: int, cutoffs: CutOffs,
                period_s: float = 0.0) -> SampleRecord:
    """Read one sample (no journal involved): tracker rows, closed truth rows, raw truth rows.

    Readings are ``period_s`` apart (the FOB's measurement period): a POINT reports the latest
    measurement, so faster POINTs would repeat it and understate the noise metric. The wait
    goes through the port's clock when it has one (the in-process emulator's simulated clock),
    so every reading carries its own receive time at no real cost.
    """
    sleep = getattr(fob.port, "sleep", time.sleep)
    bird = fob.config.addresses[0]  # a collection pairs one receiver with the truth tracker

    def spaced(read, n: int) -> TrackerReadings:
        batches = []
        for i in range(n):
            if i:
                sleep(period_s)
            batches.append(read())
        return TrackerReadings.concat(batches)

    tracker = spaced(lambda: fob.point().of_bird(bird), n_tracker)
    raw = spaced(lambda: truth.read(1), n_truth)  # one at a time: each truth reading has its own time too
    pos, quat = truth.aux.receiver2transmitter_pq(raw.position_m, raw.quat_wxyz)
    noise = (float(position_noise_m(tracker.position_m)), float(orientation_noise(tracker.quat_wxyz)),
             float(position_noise_m(pos)), float(orientation_noise(quat)))
    return SampleRecord(k, _rows(tracker.t_host_s, tracker.position_m, tracker.quat_wxyz),
                        _rows(raw.t_host_s, pos, quat), _rows(raw.t_host_s, raw.position_m, raw.quat_wxyz),
                        cutoffs.keep(noise), noise)


def _rows(t_s: np.ndarray, position_m: np.ndarray, quat_wxyz: np.ndarray) -> np.ndarray:
    """The journal's (N, 8) ``t, x, y, z, qw, qx, qy, qz`` layout."""
    return np.column_stack([t_s, position_m, quat_wxyz]).astype(float)


def collect(journal: Journal, fob, truth: TruthTracker, samples: Iterable[int], n_tracker: int, n_truth: int,
            operator: Operator | None = None, cutoffs: CutOffs = CutOffs(),
            on_sample: Callable[[Progress], None] | None = None, period_s: float = 0.0,
            on_start: Callable[[int], None] | None = None) -> Progress:
    """Take and commit each sample in ``samples``; returns the final counts.

    Each sample is one journal transaction: a crash loses at most the sample in progress.
    ``on_start(k)`` runs when sample ``k`` is in place and about to be read, ``on_sample``
    after it is committed; ``period_s`` spaces the readings (see :func:`take_sample`).
    """
    kept, rejected = journal.counts()
    state = Progress(kept, rejected, time.monotonic())
    for k in samples:
        if operator is not None and not operator.prepare(k):
            state.skipped += 1
            continue
        if on_start is not None:
            on_start(k)
        record = take_sample(k, fob, truth, n_tracker, n_truth, cutoffs, period_s)
        journal.add_sample(record)
        state.kept += record.kept
        state.rejected += not record.kept
        state.done_this_run += 1
        state.last = record
        if on_sample is not None:
            on_sample(state)
    return state


def remaining(journal: Journal, total: int) -> list[int]:
    """Sample indices in ``0..total-1`` not yet committed, ascending."""
    return sorted(set(range(total)) - set(journal.committed().tolist()))
