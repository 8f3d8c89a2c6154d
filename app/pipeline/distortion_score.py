"""How well the dynamic-distortion flag (:mod:`arreg.app.pipeline.distortion_flag`) did, when
the truth is known (simulation): ``registration.json`` ``distortion_flag``.

A frame is *bad* when the TRUE position error of the corrected tracker reading it judged (the
corrected receiver position against the simulator's true receiver position at the frame's
instant, one reading's noise included: what the user sees) exceeds :data:`TRUE_ERROR_M`, 5 mm
(Feuerstein et al., IEEE TMI 2009, detect EM errors above 5 mm). Over the frames the flag
tested: sensitivity = flagged bad / bad, specificity = unflagged good / good. Each time the
error crosses 5 mm (good at frame k-1, or the run's first frame, bad at k), the delay is the
first flagged frame of that bad stretch minus k (a stretch never flagged counts its length
plus one); ``frames_late_max`` is the largest delay, and a crossing with delay >= 2 is late.
"""
from __future__ import annotations

import numpy as np

from arreg.calib.registration_error import ErrorStats

TRUE_ERROR_M = 5e-3


def _stats_mm(values_m) -> dict:
    s = ErrorStats.of(1000 * np.asarray(values_m, float))
    return {"mean": s.mean, "median": s.median, "max": s.max, "count": s.count}


def crossing_delays(bad: np.ndarray, flagged: np.ndarray) -> list[int]:
    """Frames from each good-to-bad crossing to the first flag of its bad stretch (see the
    module docstring); ``bad``, ``flagged`` (F,) bool over consecutive tested frames."""
    bad, flagged = np.asarray(bad, bool), np.asarray(flagged, bool)
    delays, k = [], 0
    while k < len(bad):
        if bad[k] and (k == 0 or not bad[k - 1]):
            end = k
            while end < len(bad) and bad[end]:
                end += 1
            hits = np.flatnonzero(flagged[k:end])
            delays.append(int(hits[0]) if len(hits) else end - k + 1)
            k = end
        else:
            k += 1
    return delays


def score(true_error_m, flagged) -> dict:
    """Sensitivity, specificity and delays of flags (F,) against true errors (F,) m (NaN: no truth)."""
    err, flagged = np.asarray(true_error_m, float), np.asarray(flagged, bool)
    known = np.isfinite(err)
    err, flagged = err[known], flagged[known]
    bad = err > TRUE_ERROR_M
    delays = crossing_delays(bad, flagged)
    n_bad, n_good = int(bad.sum()), int((~bad).sum())
    return {"true_error_threshold_mm": TRUE_ERROR_M * 1000, "frames_scored": int(len(err)),
            "frames_bad": n_bad, "frames_good": n_good,
            "sensitivity": float(np.mean(flagged[bad])) if n_bad else None,
            "specificity": float(np.mean(~flagged[~bad])) if n_good else None,
            "crossings": len(delays), "crossings_late": int(sum(d >= 2 for d in delays)),
            "frames_late_max": max(delays) if delays else None,
            "true_error_mm": _stats_mm(err)}


class DistortionRecord:
    """The flag's per-frame numbers over a run (frames it could not test are skipped)."""

    def __init__(self, flag_record: dict):
        self.flag_record = flag_record
        self.frames_seen = 0
        self.disagreement_m: list[float] = []
        self.threshold_m: list[float] = []
        self.flagged: list[bool] = []
        self.true_error_m: list[float] = []

    def add(self, check, true_error_m: float) -> None:
        """One frame: its :class:`~arreg.app.pipeline.distortion_flag.DistortionCheck` (None:
        not tested) and the true error of the reading it judged (NaN outside simulation)."""
        self.frames_seen += 1
        if check is None:
            return
        self.disagreement_m.append(check.disagreement_m)
        self.threshold_m.append(check.threshold_m)
        self.flagged.append(check.flagged)
        self.true_error_m.append(true_error_m)

    def summary(self) -> dict:
        """``registration.json`` ``distortion_flag``: the test (:meth:`DistortionFlag.record`),
        ``frames_tested``, ``frames_untested``, ``frames_flagged``, ``disagreement_mm`` and
        ``threshold_mm`` statistics, and ``truth`` (:func:`score`; null without truth)."""
        truth = np.isfinite(self.true_error_m).any() if self.true_error_m else False
        return {**self.flag_record, "frames_tested": len(self.flagged),
                "frames_untested": self.frames_seen - len(self.flagged),
                "frames_flagged": int(np.sum(self.flagged)),
                "disagreement_mm": _stats_mm(self.disagreement_m), "threshold_mm": _stats_mm(self.threshold_m),
                "truth": score(self.true_error_m, self.flagged) if truth else None}
