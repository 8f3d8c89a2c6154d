"""Head-to-camera stations from frames: tag detection plus the tracker pose at each frame.

Works for rendered frames and for a real recording (a tracker log from ``arreg fob record``
and a video whose frame i was captured at host time ``video_start_s + i / fps``).
"""
from __future__ import annotations

import numpy as np

from arreg.calib import rotations as rot
from arreg.calib.errors import InputError
from arreg.calib.head_camera import Station
from arreg.calib.transforms import transform_from_pq
from arreg.tracking.camera.model import CameraModel
from arreg.tracking.landmarks.apriltags import TagDetector
from arreg.tracking.landmarks.board_pose import correspondences
from arreg.tracking.landmarks.layout import Fixture


def interpolate_pose(t_s: np.ndarray, position_m: np.ndarray, quat_wxyz: np.ndarray,
                     at_s: float) -> np.ndarray | None:
    """``receiver2transmitter`` (4, 4) at time ``at_s``: linear position, slerp rotation;
    None outside the log's time span."""
    if len(t_s) == 0 or at_s < t_s[0] or at_s > t_s[-1]:
        return None
    j = int(np.clip(np.searchsorted(t_s, at_s, side="right"), 1, len(t_s) - 1))
    i = j - 1
    dt = t_s[j] - t_s[i]
    f = 0.0 if dt <= 0 else (at_s - t_s[i]) / dt
    p = position_m[i] + f * (position_m[j] - position_m[i])
    return transform_from_pq(p, rot.quat_slerp(quat_wxyz[i], quat_wxyz[j], f))


def station_from_frame(image: np.ndarray, receiver2transmitter: np.ndarray, fixture: Fixture, camera: CameraModel,
                       detector: TagDetector, min_tags: int = 2) -> Station | None:
    """A station if at least ``min_tags`` fixture tags are seen, else None."""
    ids, obj, img = correspondences(detector.detect(image, camera), fixture)
    if len(ids) < min_tags:
        return None
    return Station(np.asarray(receiver2transmitter, float), obj, img)


def stations_from_recording(frames, log, fixture: Fixture, camera: CameraModel, video_start_s: float | None = None,
                            latency_s: float = 0.0, every: int = 1, min_tags: int = 2,
                            detector: TagDetector | None = None,
                            frame_times_s=None) -> tuple[list[Station], list[int]]:
    """Stations from a frame source and tracker readings (:class:`arreg.tracking.readings.TrackerReadings`,
    e.g. a tracker log's).

    Frame ``i`` is at host time ``frame_times_s[i]`` when given (``frame_times.csv``, written
    by ``arreg capture`` and the pipeline; frames past its end are skipped), else
    ``video_start_s`` (host time of frame 0; default: the log's first time) plus the frame's
    time in the video. ``latency_s`` is added (tracker-to-video delay). Returns the stations
    and their frame indices.
    A real recording should hold the head still at each station: moving frames blur and
    the interpolated pose is only as good as the motion is smooth.
    """
    if len(log) < 2:
        raise InputError(None, "tracker log", f"needs at least 2 records, got {len(log)}")
    detector = detector or TagDetector()
    t0 = float(log.t_host_s[0]) if video_start_s is None else float(video_start_s)
    stations, used = [], []
    for frame in frames:
        if frame.index % every:
            continue
        if frame_times_s is not None and frame.index >= len(frame_times_s):
            break
        t = t0 + frame.t_s if frame_times_s is None else float(frame_times_s[frame.index])
        pose = interpolate_pose(log.t_host_s, log.position_m, log.quat_wxyz, t + latency_s)
        if pose is None:
            continue
        st = station_from_frame(frame.image, pose, fixture, camera, detector, min_tags)
        if st is not None:
            stations.append(st)
            used.append(frame.index)
    return stations, used
