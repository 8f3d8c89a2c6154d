"""From raw readings to one averaged tracker pose and one truth pose per sample.

The paper's §4.1: each sample's tracker readings (11) and truth readings (3) are averaged
(positions by the mean, rotations by SVD of the summed matrices) and the noise metrics
of §3.2 decide which samples are kept (default cut-offs are the paper's).
"""
from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from arreg.calib import rotations as rot
from arreg.calib.averaging import project_to_rotation
from arreg.calib.errors import InputError
from arreg.calib.metrics import NOISE_UNIT_VECTOR
from arreg.calib.noise_cutoffs import MAX_NOISE_ORI, MAX_NOISE_POS_M, TRUTH_MAX_NOISE_ORI, TRUTH_MAX_NOISE_POS_M
from arreg.calib.readings_csv import Readings


@dataclass
class SampleSet:
    """One row per sample; poses are receiver2transmitter."""

    sample_id: np.ndarray  # (S,)
    tracker_position_m: np.ndarray  # (S, 3) measured (averaged)
    tracker_quat_wxyz: np.ndarray  # (S, 4)
    truth_position_m: np.ndarray  # (S, 3)
    truth_quat_wxyz: np.ndarray  # (S, 4)
    tracker_noise_pos_m: np.ndarray  # (S,)
    tracker_noise_ori: np.ndarray  # (S,)
    truth_noise_pos_m: np.ndarray  # (S,)
    truth_noise_ori: np.ndarray  # (S,)
    n_tracker: np.ndarray  # (S,)
    n_truth: np.ndarray  # (S,)

    def __len__(self) -> int:
        return len(self.sample_id)

    def subset(self, mask: np.ndarray) -> "SampleSet":
        return SampleSet(**{f.name: getattr(self, f.name)[mask] for f in fields(self)})

    def quiet_mask(self, max_noise_pos: float = MAX_NOISE_POS_M, max_noise_ori: float = MAX_NOISE_ORI,
                   truth_max_noise_pos: float = TRUTH_MAX_NOISE_POS_M,
                   truth_max_noise_ori: float = TRUTH_MAX_NOISE_ORI) -> np.ndarray:
        """Samples whose noise metrics are all within the cut-offs."""
        return ((self.tracker_noise_pos_m <= max_noise_pos) & (self.tracker_noise_ori <= max_noise_ori)
                & (self.truth_noise_pos_m <= truth_max_noise_pos) & (self.truth_noise_ori <= truth_max_noise_ori))


def _group_stats(ids: np.ndarray, pos: np.ndarray, quat: np.ndarray, n_groups: int):
    """Per-group mean position, SVD-mean rotation, bounding-box noise metrics, counts."""
    counts = np.bincount(ids, minlength=n_groups)
    pos_sum = np.zeros((n_groups, 3))
    np.add.at(pos_sum, ids, pos)
    mats = rot.matrix_from_quat(quat)
    mat_sum = np.zeros((n_groups, 3, 3))
    np.add.at(mat_sum, ids, mats)
    tips = mats @ NOISE_UNIT_VECTOR
    boxes = []
    for values in (pos, tips):
        hi = np.full((n_groups, 3), -np.inf)
        lo = np.full((n_groups, 3), np.inf)
        np.maximum.at(hi, ids, values)
        np.minimum.at(lo, ids, values)
        boxes.append(np.linalg.norm(hi - lo, axis=1))
    mean_pos = pos_sum / np.maximum(counts, 1)[:, None]
    mean_quat = rot.quat_from_matrix(project_to_rotation(mat_sum))
    return mean_pos, mean_quat, boxes[0], boxes[1], counts


def summarize_samples(readings: Readings, path: str | None = None) -> SampleSet:
    """Average each sample's tracker and truth readings; every sample must have both."""
    ids, inverse = np.unique(readings.sample, return_inverse=True)
    n = len(ids)
    out = {}
    for source in ("tracker", "truth"):
        mask = readings.source == source
        stats = _group_stats(inverse[mask], readings.position_m[mask], readings.quat_wxyz[mask], n)
        missing = np.flatnonzero(stats[-1] == 0)
        if len(missing):
            raise InputError(path, f"sample {int(ids[missing[0]])}",
                             f"has no {source} rows ({len(missing)} samples lack them)")
        out[source] = stats
    t, g = out["tracker"], out["truth"]
    return SampleSet(ids, t[0], t[1], g[0], g[1], t[2], t[3], g[2], g[3], t[4], g[4])
