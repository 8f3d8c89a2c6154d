"""Save what a source showed the pipeline as a recording ``arreg run --video`` can replay.

Layout of ``DIR``::

    video.mkv         the frames as captured (FFV1, lossless)
    frame_times.csv   ``frame,t_host_s``: each frame's host time (a live camera is not regular)
    tracker_log.csv   the tracker records (``arreg fob record`` format; ``# video_t0_s=`` and
                      ``# video_fps=`` give frame i's host time: t0 + i / fps)
    calib/camera.json, calib/head_camera.json (cam2receiver, board2transmitter), calib/*.npz

Replaying ``DIR`` measures the same frames with the same tracker data, so a simulated run
and its replay must agree (a test checks it); a live run leaves the same layout behind.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from arreg.app.pipeline.frame_times import write_frame_times
from arreg.app.pipeline.recording import VideoWriter
from arreg.calib.correction import save_model
from arreg.calib.json_output import write_json
from arreg.calib.pose_json import pose_to_json
from arreg.tracking.camera.model import save_camera
from arreg.tracking.fob.log import write_log
from arreg.tracking.readings import TrackerReadings


def write_calib(calib_dir: Path, camera, cam2receiver: np.ndarray, board2world: np.ndarray, models: dict,
                fixture=None) -> None:
    calib_dir.mkdir(parents=True, exist_ok=True)
    save_camera(calib_dir / "camera.json", camera)
    head = {"cam2receiver": pose_to_json(cam2receiver), "board2transmitter": pose_to_json(board2world),
            "note": "written by arreg run (pipeline export)"}
    if fixture is not None:  # the board the frames show: a replay of this folder uses it
        head["fixture"] = fixture.record()
    write_json(calib_dir / "head_camera.json", head)
    for name, model in models.items():
        save_model(model, calib_dir / f"{name}.npz")


def write_tracker_log(path: Path, t_s: np.ndarray, position_m: np.ndarray, quat_wxyz: np.ndarray,
                      meta: dict, t_sender_s: np.ndarray | None = None) -> None:
    write_log(path, TrackerReadings(np.asarray(t_s, float), np.zeros(len(t_s), dtype=int), position_m, quat_wxyz,
                                    t_sender_s=t_sender_s), meta)


class SourceExporter:
    """Frames go to ``video.mkv`` as they come; the log and calibration are written at :meth:`close`."""

    def __init__(self, out_dir: Path, size: tuple[int, int], fps: float):
        self.dir = Path(out_dir)
        self.dir.mkdir(parents=True, exist_ok=True)
        self.video = VideoWriter(self.dir / "video.mkv", size, fps, "ffv1")
        self.fps = fps
        self.times: list[float] = []

    def add(self, rgb: np.ndarray, t_s: float) -> None:
        self.video.write(rgb)
        self.times.append(t_s)

    def close(self, tracker, t0_s: float, camera, cam2receiver, board2world, models: dict,
              keep: bool = True, port: str = "sim", fixture=None) -> None:
        self.video.close(keep)
        if not keep:
            return
        none = (np.zeros(0), np.zeros((0, 3)), np.zeros((0, 4)))  # a live run that read no record
        records = none if tracker is None else (tracker.t_s, tracker.position_m, tracker.quat_wxyz)
        meta = {**({} if tracker is None else tracker.meta), "port": port,
                "video_t0_s": repr(float(t0_s)), "video_fps": repr(float(self.fps))}
        write_tracker_log(self.dir / "tracker_log.csv", *records, meta,
                          t_sender_s=None if tracker is None else tracker.t_sender_s)
        write_frame_times(self.dir / "frame_times.csv", self.times)
        write_calib(self.dir / "calib", camera, cam2receiver, board2world, models, fixture)
