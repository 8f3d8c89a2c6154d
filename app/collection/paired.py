"""Paired raw samples for the loop calibration: FOB readings and the truth device's own poses.

The journal keeps the truth tracker's raw readings (``tip2base``) so the loop can be
re-closed with new auxiliary transforms; :class:`PairedSamples` is that view of a journal
(or of a session simulated directly, without the serial protocol, for quick studies).
"""
from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from arreg.calib.auxiliary import AuxiliaryTransforms
from arreg.calib.averaging import average_quaternions
from arreg.calib.errors import InputError
from arreg.calib.readings_csv import Readings
from arreg.calib.rotations import quat_from_euler_zyx
from arreg.calib.samples import SampleSet, summarize_samples
from arreg.calib.transforms import transform_from_pq
from arreg.app.collection.journal import Journal


@dataclass
class PairedSamples:
    """S samples of T FOB readings (receiver2transmitter) and U truth readings (tip2base)."""

    sample_id: np.ndarray  # (S,)
    tracker_position_m: np.ndarray  # (S, T, 3)
    tracker_quat_wxyz: np.ndarray  # (S, T, 4)
    truth_position_m: np.ndarray  # (S, U, 3) tip2base
    truth_quat_wxyz: np.ndarray  # (S, U, 4)

    def __len__(self) -> int:
        return len(self.sample_id)

    def subset(self, mask: np.ndarray) -> "PairedSamples":
        return PairedSamples(*(getattr(self, f.name)[mask] for f in fields(self)))

    @classmethod
    def from_journal(cls, path: str | Path) -> tuple["PairedSamples", dict]:
        """Every committed sample of a journal, and its meta."""
        with Journal.open(path, writable=False) as journal:
            records, meta = journal.samples(), journal.meta()
        if not records:
            raise InputError(path, None, "journal has no samples")
        shapes = {(len(r.tracker), len(r.truth_raw)) for r in records}
        if len(shapes) != 1:
            raise InputError(path, None, f"samples differ in reading counts {sorted(shapes)}")
        t = np.stack([r.tracker for r in records])
        g = np.stack([r.truth_raw for r in records])
        return cls(np.array([r.k for r in records]), t[..., 1:4], t[..., 4:8], g[..., 1:4], g[..., 4:8]), meta

    @classmethod
    def simulate(cls, lab, n_samples: int, seed: int, first_sample: int = 0) -> "PairedSamples":
        """A session straight from the simulated lab (no serial protocol; quantised like the FOB).

        Samples the simulated person cannot reach are left out (see ``reachable_sessions``).
        """
        from arreg.app.collection.sim_placement import CHUNK, reachable_sessions

        parts = []
        for lo in range(first_sample, first_sample + n_samples, CHUNK):
            for s in reachable_sessions(lab, min(CHUNK, first_sample + n_samples - lo), seed, lo):
                parts.append(cls._from_session(lab, s))
        return cls(*(np.concatenate([getattr(p, f.name) for p in parts]) for f in fields(cls)))

    @classmethod
    def _from_session(cls, lab, s) -> "PairedSamples":
        n, t = s.tracker_position_m.shape[:2]
        u = s.truth_position_m.shape[1]
        pos, quat = lab.measure_from_normals(s.tracker_position_m.reshape(-1, 3), s.tracker_quat_wxyz.reshape(-1, 4),
                                             s.tracker_normals.reshape(-1, 3, 3), quantize=True)
        tip_p, tip_e = lab.faro.read_from_normals(s.truth_position_m.reshape(-1, 3), s.truth_quat_wxyz.reshape(-1, 4),
                                                  s.truth_normals.reshape(-1, 6))
        tip_q = quat_from_euler_zyx(tip_e[:, 0], tip_e[:, 1], tip_e[:, 2])
        return cls(s.sample_id, pos.reshape(n, t, 3), quat.reshape(n, t, 4), tip_p.reshape(n, u, 3),
                   tip_q.reshape(n, u, 4))

    def averaged(self) -> tuple[np.ndarray, np.ndarray]:
        """Per sample ``(tip2base, receiver2transmitter)`` (S, 4, 4): mean position, SVD-mean rotation."""
        tip = transform_from_pq(self.truth_position_m.mean(axis=1), average_quaternions(self.truth_quat_wxyz))
        fob = transform_from_pq(self.tracker_position_m.mean(axis=1), average_quaternions(self.tracker_quat_wxyz))
        return tip, fob

    def readings(self, aux: AuxiliaryTransforms) -> Readings:
        """Interchange rows with the truth closed through ``aux`` (tracker rows, then truth rows, per sample)."""
        n, t = self.tracker_position_m.shape[:2]
        u = self.truth_position_m.shape[1]
        g_pos, g_quat = aux.receiver2transmitter_pq(self.truth_position_m, self.truth_quat_wxyz)
        pos = np.concatenate([self.tracker_position_m, g_pos], axis=1).reshape(-1, 3)
        quat = np.concatenate([self.tracker_quat_wxyz, g_quat], axis=1).reshape(-1, 4)
        source = np.tile(np.array(["tracker"] * t + ["truth"] * u), n)
        return Readings(np.repeat(self.sample_id, t + u), source, pos, quat)

    def sample_set(self, aux: AuxiliaryTransforms) -> SampleSet:
        return summarize_samples(self.readings(aux))
