"""One receive time per reading, when one read of a port or socket delivers several.

A read returns whatever arrived since the previous one: usually one record per sensor, several
when the host was late (a busy machine, a USB adapter's latency timer, a sender's burst). The
read's time is when the *last* of them was read; the earlier ones arrived earlier. Stamping
them all with the read's time gave consecutive readings the same time stamp, which the
pipeline counts as faults and drops (:class:`~arreg.app.pipeline.tracker_stream.TrackerStream`).

:class:`ReceiveTimes` back-dates each reading by how long before the read it arrived
(``behind_s``: the caller knows, e.g. a device streaming at a known record period puts record
``i`` of ``n`` of one sensor ``(n - 1 - i)`` periods before the last), but

* never before the floor: the previous read (what this read delivered was not there yet), or
  the moment the stream was asked for;
* strictly increasing per sensor across reads: a stamp not after the sensor's previous one is
  moved to :data:`MIN_STEP_S` after it (the ties the floor makes, or a read of readings whose
  spacing nobody knows; such a stamp may pass the read's time by as many microseconds).

The read's own time stays what it was: the caller keeps it as ``t_read_s``
(:class:`~arreg.tracking.readings.TrackerReadings`), e.g. for the latency ``arreg serve`` adds
from the bytes read to the message written.
"""
from __future__ import annotations

import math

import numpy as np

#: the step that breaks a tie: tracker logs keep microseconds (``%.6f``,
#: :mod:`arreg.tracking.fob.log`), so any finer step would round back into a duplicate there
MIN_STEP_S = 1e-6


class ReceiveTimes:
    """Per-reading receive times on one host clock (see the module doc); one per stream source."""

    def __init__(self) -> None:
        self.floor_s = -math.inf  # no reading of the next read arrived before this
        self._last: dict[int, float] = {}  # sensor -> its latest stamp

    def not_before(self, t_s: float) -> None:
        """Nothing read from now on arrived before ``t_s`` (e.g. the stream was just asked for)."""
        self.floor_s = max(self.floor_s, t_s)

    def stamps(self, t_read_s: float, sensors: list[int], behind_s: list[float]) -> np.ndarray:
        """(N,) receive times of the N readings one read at ``t_read_s`` delivered, in order;
        ``behind_s``: how long before the read each arrived (>= 0). The read becomes the floor."""
        floor, last, step = self.floor_s, self._last, MIN_STEP_S
        out = []
        for sensor, behind in zip(sensors, behind_s):
            t = t_read_s - behind
            if t < floor:
                t = floor
            previous = last.get(sensor)
            if previous is not None and t < previous + step:
                t = previous + step
            last[sensor] = t
            out.append(t)
        self.floor_s = max(floor, t_read_s)
        return np.array(out, dtype=float)


def periods_behind(sensors: list[int], period_s: float) -> list[float]:
    """``behind_s`` of records streamed one per ``period_s`` per sensor: each record is as many
    periods before the read as its sensor has records after it in the read (the last of each
    sensor arrived at the read; a group of one record per sensor is one measurement)."""
    later: dict[int, int] = {}
    behind = [0.0] * len(sensors)
    for i in range(len(sensors) - 1, -1, -1):
        k = later.get(sensors[i], 0)
        behind[i] = k * period_s
        later[sensors[i]] = k + 1
    return behind
