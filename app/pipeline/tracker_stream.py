"""The tracker reading for a video frame's time, and the tracker-to-video latency.

Tracker records (~100 Hz) and video frames (30 Hz) are stamped by the same host clock but
not at the same moments: the pose for frame time ``t`` is interpolated (lerp for position,
slerp for orientation) between the two records around ``t + latency``. ``latency`` is how
much later the tracker stamps a physical instant than the camera does (transport, filtering
and capture delays); it can be estimated from the data by matching the head's angular speed
seen by the tracker with the one seen by the camera (:func:`estimate_latency`).

A frame whose interpolation would bridge a gap longer than ``max_gap_s`` (a dropout), or
lies outside the recorded span, gets no pose and is marked, never extrapolated.

Records must come in time order: a log whose time goes backwards is rejected where it is
read (:func:`arreg.tracking.fob.log.read_log`: one-line error naming the file and line), since
sorting would hide a clock or recording fault behind plausible poses. Records with the
same stamp (a batch read) keep the last one and are counted (``duplicates_dropped``).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from arreg.calib import rotations as rot

OK, DROPOUT, OUT_OF_SPAN = "ok", "dropout", "no_tracker_data"


@dataclass(frozen=True)
class TrackerStream:
    """Timestamped receiver2transmitter records of one bird.

    Parameters
    ----------
    t_s : (N,) host time, non-decreasing.
    position_m : (N, 3) transmitter frame.
    quat_wxyz : (N, 4) receiver2transmitter.
    latency_s : see the module docstring.
    max_gap_s : longest record gap interpolated across.
    duplicates_dropped : records dropped for repeating a time stamp (counted on construction,
        carried by :meth:`with_latency`).
    """

    t_s: np.ndarray
    position_m: np.ndarray
    quat_wxyz: np.ndarray
    latency_s: float = 0.0
    max_gap_s: float = 0.1
    duplicates_dropped: int = 0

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
        object.__setattr__(self, "quat_wxyz", rot.normalize(np.asarray(self.quat_wxyz, float).reshape(-1, 4)[keep]))

    @classmethod
    def from_log(cls, log, bird: int | None = None, **kwargs) -> "TrackerStream":
        """From a :class:`arreg.tracking.fob.log.TrackerLog` (the lowest bird address unless ``bird``)."""
        b = int(np.min(log.bird)) if bird is None else bird
        m = log.bird == b
        return cls(log.t_host_s[m], log.position_m[m], log.quat_wxyz[m], **kwargs)

    def with_latency(self, latency_s: float) -> "TrackerStream":
        return TrackerStream(self.t_s, self.position_m, self.quat_wxyz, latency_s, self.max_gap_s,
                             self.duplicates_dropped)

    def faults(self) -> dict:
        """``{"records", "duplicate_timestamps", "gaps", "longest_gap_s"}``: records kept,
        records dropped for a repeated stamp, gaps longer than ``max_gap_s`` (frames inside
        them are dropouts) and the longest gap, seconds."""
        dt = np.diff(self.t_s)
        return {"records": int(len(self.t_s)), "duplicate_timestamps": self.duplicates_dropped,
                "gaps": int(np.count_nonzero(dt > self.max_gap_s)), "longest_gap_s": float(dt.max())}

    def poses_at(self, frame_t_s) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions (M, 3), quaternions (M, 4) and status (M,) strings for frame times (M,).

        Positions/quaternions are NaN where the status is not ``"ok"``.
        """
        t = np.atleast_1d(np.asarray(frame_t_s, float)) + self.latency_s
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


def angular_speed(t_s: np.ndarray, quat_wxyz: np.ndarray, stride: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Mid-interval times (M-stride,) and angular speeds (M-stride,) rad/s of an orientation
    series, over ``stride`` samples (a longer baseline divides the noise of the rate)."""
    dt = t_s[stride:] - t_s[:-stride]
    ang = rot.angle_between_rad(quat_wxyz[:-stride], quat_wxyz[stride:])
    return 0.5 * (t_s[:-stride] + t_s[stride:]), ang / dt


def estimate_latency(stream: TrackerStream, frame_t_s: np.ndarray, vision_quat_wxyz: np.ndarray,
                     max_lag_s: float = 0.25, step_s: float = 0.001, stride: int = 3) -> dict:
    """Tracker-to-video latency by cross-correlating angular speeds.

    Parameters
    ----------
    stream : tracker records (its own ``latency_s`` is ignored).
    frame_t_s : (M,) frame times.
    vision_quat_wxyz : (M, 4) camera orientation seen from the landmarks (any fixed frame:
        only its rate of change is used); NaN rows where no pose was found.

    Returns
    -------
    ``{"latency_s", "correlation", "pairs"}``; latency NaN when fewer than 20 frame pairs
    ``stride`` apart have a vision pose or the motion is too small to correlate. Only the
    angular speed is compared: it is the same for the camera and the receiver rigidly
    carrying it, whatever ``cam2receiver`` is.
    """
    ft = np.asarray(frame_t_s, float)
    vq = np.asarray(vision_quat_wxyz, float)
    valid = np.all(np.isfinite(vq), axis=1)
    pair = valid[:-stride] & valid[stride:]
    if pair.sum() < 20:
        return {"latency_s": float("nan"), "correlation": float("nan"), "pairs": int(pair.sum())}
    _, w_vis = angular_speed(ft, np.where(valid[:, None], vq, rot.IDENTITY_WXYZ), stride)
    if np.std(w_vis[pair]) < 1e-3:
        return {"latency_s": float("nan"), "correlation": float("nan"), "pairs": int(pair.sum())}
    lags = np.arange(-max_lag_s, max_lag_s + step_s / 2, step_s)
    free = stream.with_latency(0.0)
    scores = np.full(len(lags), -np.inf)
    for k, lag in enumerate(lags):
        _, q, status = free.poses_at(ft + lag)
        ok = status == OK
        m = pair & ok[:-stride] & ok[stride:]  # dropouts and the ends of the log drop out of the sum
        if m.sum() < 20:
            continue
        _, w_trk = angular_speed(ft, np.where(ok[:, None], q, rot.IDENTITY_WXYZ), stride)
        scores[k] = np.corrcoef(w_trk[m], w_vis[m])[0, 1]
    if not np.isfinite(scores).any():
        return {"latency_s": float("nan"), "correlation": float("nan"), "pairs": int(pair.sum())}
    k = int(np.argmax(scores))
    lag = lags[k]
    if 0 < k < len(lags) - 1 and np.all(np.isfinite(scores[k - 1:k + 2])):
        a, b, c = scores[k - 1:k + 2]
        denom = a - 2 * b + c
        if denom < 0:  # parabola through the peak: sub-step estimate
            lag += 0.5 * step_s * (a - c) / denom
    return {"latency_s": float(lag), "correlation": float(scores[k]), "pairs": int(pair.sum())}
