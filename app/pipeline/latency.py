"""The tracker-to-video latency: how much later the tracker stamps a physical instant than the
camera does (transport, filtering and capture delays).

It is estimated from the data by matching the head's angular speed seen by the tracker with
the one seen by the camera from the landmarks (:func:`estimate_latency`); a run with
``tracker_latency_s = None`` does so on its first frames (:func:`estimate_from_source`).
"""
from __future__ import annotations

import numpy as np

from arreg.app.pipeline.hybrid import usable_detections
from arreg.app.pipeline.sources.base import Source
from arreg.app.pipeline.tracker_stream import OK, TrackerStream
from arreg.calib import rotations as rot
from arreg.tracking.landmarks.apriltags import TagDetector
from arreg.tracking.landmarks.board_pose import board_pose

PREPASS_FRAMES = 150


def estimate_from_source(source: Source, detector: TagDetector, n_frames: int = PREPASS_FRAMES) -> dict:
    """:func:`estimate_latency` from the first ``n_frames`` frames' landmark poses (no overlays
    drawn) against the source's tracker records."""
    t, quats = [], []
    for k, item in enumerate(source.frames()):
        if k >= n_frames:
            break
        dets = usable_detections(detector.detect(item.frame.image, source.camera), source.camera)
        bp = board_pose(dets, source.fixture, source.camera)
        t.append(item.frame.t_s)
        quats.append(rot.quat_from_matrix(bp.board2cam[:3, :3]) if bp is not None else np.full(4, np.nan))
    return estimate_latency(source.tracker_records(), np.array(t), np.array(quats))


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
    stream : tracker records.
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
    scores = np.full(len(lags), -np.inf)
    for k, lag in enumerate(lags):
        _, q, status = stream.poses_at(ft + lag)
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
