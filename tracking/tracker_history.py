"""What a tracker has sent so far, read on demand: the live pipeline's and the capture's view.

A live camera frame taken at host time ``t`` needs the tracker's readings up to ``t`` (and a
little past, to interpolate). :class:`TrackerHistory` reads batches from a
:class:`~arreg.tracking.tracker_port.Tracker` only when asked (:meth:`TrackerHistory.pump_until`),
so a FOB on a simulated port advances its clock no further than the frames need, and keeps
every batch in order for the log written afterwards.
"""
from __future__ import annotations

import bisect

from arreg.tracking.readings import TrackerReadings
from arreg.tracking.tracker_port import Tracker


class TrackerHistory:
    """Every batch read from ``tracker`` (opened by the caller, closed by it too)."""

    def __init__(self, tracker: Tracker):
        self.tracker = tracker
        self.clock = tracker.clock
        self._stream = tracker.readings()
        self._batches: list[TrackerReadings] = []  # every batch read, in order
        self._ends: list[float] = []  # the last host time of each batch

    def pump_until(self, t_needed_s: float, max_wait_s: float) -> None:
        """Read batches until one ends past ``t_needed_s`` or ``max_wait_s`` (tracker clock) passed."""
        deadline = self.clock() + max_wait_s
        while (not self._ends or self._ends[-1] < t_needed_s) and self.clock() < deadline:
            batch = next(self._stream)
            self._batches.append(batch)
            self._ends.append(float(batch.t_host_s[-1]))

    def readings(self, since_s: float | None = None) -> TrackerReadings:
        """The readings of the batches ending at or after ``since_s`` (all of them: None), in order."""
        first = 0 if since_s is None else bisect.bisect_left(self._ends, since_s)
        return TrackerReadings.concat(self._batches[first:])
