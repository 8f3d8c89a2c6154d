"""Faults the pipeline marks per frame instead of crashing or reporting a wrong number.

Every frame gets ``flags`` (the ``flags`` column of ``registration_frames.csv``, kinds joined
by ``;``, empty for a clean frame), independent of the variant:

``frame_gap``
    the frame came more than ``GAP_FACTOR`` frame intervals after the previous one: frames
    were dropped before it (by the camera, or cut from a recording; seen only when frames
    carry their own times: ``frame_times.csv``, a live camera, the simulator).
``dropout``
    the tracker records around the frame's time are more than ``max_tracker_gap_s`` apart.
``no_tracker_data``
    the frame's time is outside the tracker records' span.
``outside_table``
    the tracker reading lies outside a correction model's calibrated volume.
``no_landmarks``
    no correction landmark was usable in the frame.
``distortion``
    the corrected tracker reading and the landmark pose disagree by more than the reading's
    error bound plus the landmark pose's own uncertainty: the field changed since the table
    was built (a metal object moved in), :mod:`arreg.app.pipeline.distortion_flag`.

A variant without a pose for a frame (status ``dropout``, ``no_tracker_data``,
``outside_table``, or ``no_landmarks`` for vision / PnP) contributes nothing to its
misregistration statistics; its ``frames`` counts say how many there were and
``frames_measured`` how many frames the statistics come from. The run's totals go to
``registration.json`` under ``faults`` (:meth:`FaultMarker.summary`).
"""
from __future__ import annotations

from collections import Counter

from arreg.app.pipeline.distortion_flag import DISTORTION
from arreg.app.pipeline.tracker_stream import DROPOUT, OK, OUT_OF_SPAN

FRAME_GAP, OUTSIDE_TABLE, NO_LANDMARKS = "frame_gap", "outside_table", "no_landmarks"
FAULT_KINDS = (FRAME_GAP, DROPOUT, OUT_OF_SPAN, OUTSIDE_TABLE, NO_LANDMARKS, DISTORTION)
GAP_FACTOR = 1.5  # a live camera's interval jitters by a few ms; a dropped frame doubles it


class FaultMarker:
    """Flags frames one by one and keeps the run's counts.

    Parameters
    ----------
    fps : the source's nominal frame rate, frames per second.
    """

    def __init__(self, fps: float):
        self.fps = float(fps)
        self.counts: Counter = Counter()
        self.frames = 0
        self.flagged = 0
        self.dropped_frames = 0
        self._last_t: float | None = None

    def flags(self, t_s: float, tracker_status: str, n_landmarks: int, variant_statuses,
              distortion: bool = False) -> list[str]:
        """Fault kinds of one frame, in ``FAULT_KINDS`` order; ``distortion``: the frame's
        :class:`~arreg.app.pipeline.distortion_flag.DistortionFlag` test failed."""
        found = set()
        if self._last_t is not None:
            dt = t_s - self._last_t
            if dt > GAP_FACTOR / self.fps:
                found.add(FRAME_GAP)
                self.dropped_frames += max(1, round(dt * self.fps) - 1)
        self._last_t = t_s
        if tracker_status != OK:
            found.add(tracker_status)
        if OUTSIDE_TABLE in variant_statuses:
            found.add(OUTSIDE_TABLE)
        if n_landmarks == 0:
            found.add(NO_LANDMARKS)
        if distortion:
            found.add(DISTORTION)
        flags = [k for k in FAULT_KINDS if k in found]
        self.frames += 1
        self.flagged += bool(flags)
        self.counts.update(flags)
        return flags

    def summary(self, tracker, source_faults: dict | None) -> dict:
        """``registration.json`` ``faults``: ``frames_in`` (frames processed), ``frames_clean``,
        ``frames_flagged.<kind>`` (every kind, 0 when absent; a frame may have several),
        ``frames_dropped`` (estimated from the frame-time gaps), ``tracker`` (records,
        duplicate_timestamps, gaps, longest_gap_s: :meth:`TrackerStream.faults`; null when a
        live run got no record) and ``video`` (a recording: ``frames`` decoded,
        ``timestamps`` rows, ``frames_without_time`` (decoded but not processed: no time),
        ``times_without_frame``, ``complete``; null for other sources)."""
        return {"frames_in": self.frames,
                "frames_clean": self.frames - self.flagged,
                "frames_flagged": {k: int(self.counts.get(k, 0)) for k in FAULT_KINDS},
                "frames_dropped": int(self.dropped_frames),
                "tracker": tracker.faults() if tracker is not None else None,
                "video": source_faults}
