"""The tracker reading for a video frame's time.

Tracker records (~100 Hz) and video frames (30 Hz) are stamped by the same host clock but
not at the same moments: the pose for a time ``t`` is interpolated (lerp for position, slerp
for orientation) between the two records around it. The tracker stamps a physical instant
later than the camera does, so the pipeline asks for the pose at ``frame time + latency``
(:mod:`arreg.app.pipeline.frame`, :mod:`arreg.app.pipeline.latency`).

A time whose interpolation would bridge a gap longer than ``max_gap_s`` (a dropout), or
lies outside the recorded span, gets no pose and is marked, never extrapolated.

Records must come in time order: a log whose time goes backwards is rejected where it is
read (:func:`arreg.tracking.fob.log.read_log`: one-line error naming the file and line),
since sorting would hide a clock or recording fault behind plausible poses. Records with the
same stamp (a batch read) keep the last one and are counted (``duplicates_dropped``).
Quaternions arrive normalised from the boundary that read them (the record decoder, the
log reader) and are not normalised again here.
"""
from __future__ import annotations

import bisect
from dataclasses import dataclass, field

import numpy as np

from arreg.calib import rotations as rot
from arreg.tracking.readings import TrackerReadings

OK, DROPOUT, OUT_OF_SPAN = "ok", "dropout", "no_tracker_data"
_NO_POSITION, _NO_QUAT = np.full(3, np.nan), np.full(4, np.nan)


@dataclass(frozen=True)
class FrameReading:
    """The tracker's receiver2transmitter pose at one instant: ``position_m`` (3,),
    ``quat_wxyz`` (4,), and ``status`` (``ok``, ``dropout``, ``no_tracker_data``); position and
    quaternion are NaN when the status is not ``ok``."""

    position_m: np.ndarray
    quat_wxyz: np.ndarray
    status: str

    @classmethod
    def missing(cls, status: str) -> "FrameReading":
        return cls(_NO_POSITION, _NO_QUAT, status)


@dataclass(frozen=True)
class TrackerStream:
    """Timestamped receiver2transmitter records of one bird.

    Parameters
    ----------
    t_s : (N,) host time, non-decreasing.
    position_m : (N, 3) transmitter frame.
    quat_wxyz : (N, 4) receiver2transmitter, unit.
    max_gap_s : longest record gap interpolated across.
    duplicates_dropped : records dropped for repeating a time stamp (counted on construction).
    t_sender_s : (N,) the sender's own stamps (an OpenIGTLink header's), or None; kept for the
        tracker log a run saves, never used for timing (the host clock is the video's).
    meta : what the tracker said about itself (:meth:`arreg.tracking.tracker_port.Tracker.meta`),
        for the same log.
    """

    t_s: np.ndarray
    position_m: np.ndarray
    quat_wxyz: np.ndarray
    max_gap_s: float = 0.1
    duplicates_dropped: int = 0
    t_sender_s: np.ndarray | None = None
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        t = np.asarray(self.t_s, float)
        if t.ndim != 1 or len(t) < 2:
            raise ValueError("a tracker stream needs at least two records")
        if np.any(np.diff(t) < 0):
            raise ValueError("tracker record times go backwards")
        # Records stamped at the same instant (a batch read) are spread by keeping the last one.
        keep = np.append(np.diff(t) > 0, True)
        object.__setattr__(self, "duplicates_dropped", int(self.duplicates_dropped + np.count_nonzero(~keep)))
        object.__setattr__(self, "t_s", t[keep])
        object.__setattr__(self, "position_m", np.asarray(self.position_m, float).reshape(-1, 3)[keep])
        object.__setattr__(self, "quat_wxyz", np.asarray(self.quat_wxyz, float).reshape(-1, 4)[keep])
        if self.t_sender_s is not None:
            object.__setattr__(self, "t_sender_s", np.asarray(self.t_sender_s, float)[keep])
        object.__setattr__(self, "_times", self.t_s.tolist())  # bisect on a list: the per-frame lookup

    @classmethod
    def from_readings(cls, readings: TrackerReadings, bird: int | None = None, **kwargs) -> "TrackerStream":
        """The records of one bird (the lowest address unless ``bird``) of a batch of readings."""
        b = min(readings.birds()) if bird is None else bird
        one = readings.of_bird(b)
        return cls(one.t_host_s, one.position_m, one.quat_wxyz, t_sender_s=one.t_sender_s, **kwargs)

    def faults(self) -> dict:
        """``{"records", "duplicate_timestamps", "gaps", "longest_gap_s"}``: records kept,
        records dropped for a repeated stamp, gaps longer than ``max_gap_s`` (frames inside
        them are dropouts) and the longest gap, seconds."""
        dt = np.diff(self.t_s)
        return {"records": int(len(self.t_s)), "duplicate_timestamps": self.duplicates_dropped,
                "gaps": int(np.count_nonzero(dt > self.max_gap_s)), "longest_gap_s": float(dt.max())}

    def poses_at(self, t_s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions (M, 3), quaternions (M, 4) and status (M,) strings at host times (M,).

        Positions/quaternions are NaN where the status is not ``"ok"``.
        """
        t = np.atleast_1d(np.asarray(t_s, float))
        i = np.clip(np.searchsorted(self.t_s, t, side="right") - 1, 0, len(self.t_s) - 2)
        t0, t1 = self.t_s[i], self.t_s[i + 1]
        status = np.full(len(t), OK, dtype=object)
        status[(t1 - t0) > self.max_gap_s] = DROPOUT
        status[(t < self.t_s[0]) | (t > self.t_s[-1])] = OUT_OF_SPAN
        f = np.clip((t - t0) / (t1 - t0), 0.0, 1.0)
        p = (1 - f)[:, None] * self.position_m[i] + f[:, None] * self.position_m[i + 1]
        q = rot.quat_slerp(self.quat_wxyz[i], self.quat_wxyz[i + 1], f)
        bad = status != OK
        p[bad], q[bad] = np.nan, np.nan
        return p, q, status

    def reading_at(self, t_s: float) -> FrameReading:
        """The pose at one host time: :meth:`poses_at` for a single time, without the batch."""
        times = self._times
        if t_s < times[0] or t_s > times[-1]:
            return FrameReading.missing(OUT_OF_SPAN)
        i = min(max(bisect.bisect_right(times, t_s) - 1, 0), len(times) - 2)
        t0, t1 = times[i], times[i + 1]
        if t1 - t0 > self.max_gap_s:
            return FrameReading.missing(DROPOUT)
        f = min(max((t_s - t0) / (t1 - t0), 0.0), 1.0)
        p = (1 - f) * self.position_m[i] + f * self.position_m[i + 1]
        return FrameReading(p, rot.quat_slerp(self.quat_wxyz[i], self.quat_wxyz[i + 1], f), OK)
