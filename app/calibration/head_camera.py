"""The head camera's pose on the tracker receiver (what ``arreg calibrate head-camera`` runs).

Hand-eye calibration in the manner of Bajura & Neumann: the head is held at stations around
the fixed board; at each, the tracker gives ``receiver2transmitter`` and the camera sees the
board. Stations come from the simulated lab (:func:`simulated_stations`: rendered frames,
tracker poses measured through the lab's distorted field) or from a recording
(:func:`recorded_stations`: a video and a tracker log). Either may have its tracker poses
corrected by a correction model first. :func:`calibrate_head_camera` solves
(:func:`arreg.calib.head_camera.solve_head_camera`: every closed form, then the refinement),
checks the stations and the answer (:mod:`arreg.calib.head_camera_checks`) and, on a
simulated lab, measures the error against the simulator's truth.

The result file, format ``arreg-head-camera/1``: ``cam2receiver`` and ``board2transmitter``
in the one pose shape (:mod:`arreg.calib.pose_json`; the pipeline reads them there), the
chosen method, residuals and leave-one-out error, every closed form, the camera, the
fixture (``{"file", "path", "sha256"}``: ``arreg run --calib`` uses that board), the provenance; with a correction model on a simulated lab also the ``uncorrected`` solution and
``improvement_from_correction``.
"""
from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from arreg.app.calibration.provenance import PathLike, provenance
from arreg.calib import rotations as rot
from arreg.calib.errors import InputError
from arreg.calib.hand_eye import residuals_between
from arreg.calib.head_camera import NoiseModel, Station, board2cam_pnp, solve_head_camera
from arreg.calib.head_camera_checks import board_consistency, leave_one_out, station_warnings
from arreg.calib.json_output import write_json
from arreg.calib.metrics import orientation_bias_deg
from arreg.calib.pose_json import pose_to_json
from arreg.calib.transforms import pq_from_transform, transform_from_pq
from arreg.tracking.camera.model import CameraModel, load_camera
from arreg.tracking.landmarks.layout import Fixture

FORMAT = "arreg-head-camera/1"
# What a hand-held head gives: corner noise (px), tracker orientation (deg) and position (m) noise.
DEFAULT_NOISE = NoiseModel(0.1, 1.5, 0.005)


@dataclass(frozen=True)
class StationSet:
    """Stations from one version of the tracker poses; ``tracker_error`` is that version's error
    against the simulator's truth (None for a recording)."""

    stations: list[Station]
    tracker_error: dict | None = None


@dataclass(frozen=True)
class HeadCameraStations:
    """What the solve needs: station sets by name (``raw``, ``corrected``), the camera, the truth
    (``cam2receiver``, ``board2transmitter``, (4, 4), simulated only), and what to record about
    where they came from (``source``: the video, named in errors; ``provenance``: extra keys)."""

    sets: dict[str, StationSet]
    camera: CameraModel
    truth: dict[str, np.ndarray] | None = None
    source: str | None = None
    provenance: dict = field(default_factory=dict)
    fixture: dict | None = None  # Fixture.record() of the board the stations saw


def _corrected(correction: PathLike, position_m: np.ndarray, quat_wxyz: np.ndarray):
    """Tracker poses through a correction model file (``arreg lut build``)."""
    from arreg.calib import correction as methods  # looked up per call: the registry loads models by name

    return methods.load_model(correction).correct(position_m, quat_wxyz)


def simulated_stations(fixture: Fixture, lab: str = "unc-lab", rig: PathLike | None = None,
                       camera: PathLike | None = None, n_stations: int = 20, seed: int = 0,
                       correction: PathLike | None = None,
                       log: Callable[[str], None] | None = None) -> HeadCameraStations:
    """``n_stations`` rendered stations of the simulated head rig in ``lab`` (a name or a TOML).

    ``rig`` is a head-rig TOML (default ``assets/fixtures/head_rig.toml``), ``camera`` a camera
    JSON (default: the rig's true camera); the tracker poses are the lab's measurements of the
    true ones, and with ``correction`` (a model file) also corrected by it. Files are read in
    that order (rig, camera, lab, correction), before any rendering. ``log`` gets one line.
    """
    from arreg.app.render.head_rig import DEFAULT_RIG, HeadRig, simulate_stations
    from arreg.tracking.camera.stations import station_from_frame
    from arreg.tracking.landmarks.apriltags import TagDetector
    from arreg.tracking.resources import lab_path
    from arreg.tracking.sim.lab import Lab

    rig_path = rig or DEFAULT_RIG
    head = HeadRig.from_toml(rig_path)
    model = load_camera(camera) if camera else head.camera
    the_lab = Lab.from_toml(lab_path(lab))
    rng = np.random.default_rng(seed)
    if log is not None:
        log(f"rendering {n_stations} stations of the simulated rig in {the_lab.name}")
    sim, ss = simulate_stations(head, fixture, n_stations, rng)
    p, q = pq_from_transform(ss.receiver2transmitter_true)
    mp, mq = the_lab.measure(p, q, rng)
    variants = {"raw": (mp, mq)}
    if correction:
        variants["corrected"] = _corrected(correction, mp, mq)
    detector = TagDetector()
    sets = {}
    for name, (vp, vq) in variants.items():
        t = transform_from_pq(vp, vq)
        stations = [station_from_frame(f, t[i], fixture, model, detector) for i, f in enumerate(ss.frames)]
        tracker_error = {"position_mm_mean": float(1000 * np.mean(np.linalg.norm(vp - p, axis=1))),
                         "orientation_deg_mean": float(np.mean(rot.angle_between_deg(vq, q))),
                         "orientation_bias_deg": orientation_bias_deg(q, vq)}
        sets[name] = StationSet([s for s in stations if s is not None], tracker_error)
    truth = {"cam2receiver": head.cam2receiver, "board2transmitter": sim.board2world}
    return HeadCameraStations(sets, model, truth, provenance={"lab": the_lab.name, "rig": str(rig_path)},
                              fixture=fixture.record())


def recorded_stations(fixture: Fixture, video: PathLike, tracker_log: PathLike, camera: PathLike,
                      correction: PathLike | None = None, video_start_s: float | None = None,
                      latency_s: float = 0.0, every: int = 1) -> HeadCameraStations:
    """Stations from a recorded video of the board and the tracker log recorded with it.

    ``camera`` is the camera JSON (``arreg calibrate camera``). Frames are paired with the log
    by host time: ``frame_times.csv`` beside the video when there is one (``arreg capture``,
    ``arreg run --save-source``), else ``video_start_s`` (the host time of frame 0; default
    the log's ``video_t0_s``, else its first time) plus the frame's time in the video.
    ``latency_s`` is the tracker-to-video delay; every ``every``-th frame is used. With
    ``correction`` the logged poses are corrected first.
    """
    from arreg.app.pipeline.frame_times import read_frame_times
    from arreg.tracking.camera.frame_sources import open_source
    from arreg.tracking.camera.stations import stations_from_recording
    from arreg.tracking.fob.log import read_log

    model = load_camera(camera)
    log = read_log(tracker_log)
    readings = log.readings
    frame_times = read_frame_times(Path(video).with_name("frame_times.csv"))
    if video_start_s is None and "video_t0_s" in log.meta:
        video_start_s = float(log.meta["video_t0_s"])
    if correction:
        p, q = _corrected(correction, readings.position_m, readings.quat_wxyz)
        readings = dataclasses.replace(readings, position_m=p, quat_wxyz=q)
    stations, frames = stations_from_recording(open_source(video), readings, fixture, model, video_start_s,
                                               latency_s, every, frame_times_s=frame_times)
    name = "corrected" if correction else "raw"
    return HeadCameraStations({name: StationSet(stations)}, model, source=os.fspath(video),
                              provenance={"frames_used": frames}, fixture=fixture.record())


@dataclass(frozen=True)
class HeadCameraSolve:
    """One station set's solution, its checks and, when simulated, its error against the truth."""

    cam2receiver: np.ndarray  # (4, 4)
    board2transmitter: np.ndarray  # (4, 4)
    method: str  # the closed form the refinement started from
    refinement: str
    stations: int
    warnings: list[str]
    reprojection_rms_px: float
    board_consistency: dict  # spread of T_i X C_i: rotation deg, translation mm
    closed_forms: dict  # method -> {"rms_px", "cam2receiver" (pose JSON), errors vs truth}
    truth_error: dict | None = None  # {"rotation_error_deg", "translation_error_mm"}
    leave_one_out_px: np.ndarray | None = None  # (N,) reprojection RMS per held-out station
    tracker_error: dict | None = None

    def to_json(self) -> dict:
        residuals = {"reprojection_rms_px": self.reprojection_rms_px, "board_consistency": self.board_consistency}
        if self.leave_one_out_px is not None:
            loo = self.leave_one_out_px
            residuals["leave_one_out_rms_px"] = {"median": float(np.median(loo)), "max": float(loo.max()),
                                                 "per_station": loo.tolist()}
        out = {"cam2receiver": pose_to_json(self.cam2receiver), "board2transmitter": pose_to_json(self.board2transmitter),
               "method": self.method, "refinement": self.refinement, "stations": self.stations,
               "warnings": self.warnings, "residuals": residuals, "closed_forms": self.closed_forms}
        if self.truth_error is not None:
            out["truth"] = self.truth_error
        if self.tracker_error:
            out["tracker_error"] = self.tracker_error
        return out


@dataclass(frozen=True)
class HeadCameraResult:
    """The calibration: ``solves`` by station set (``raw``, ``corrected``), the camera, provenance.

    ``main`` is the solve the result stands for: from corrected poses when there are any.
    """

    solves: dict[str, HeadCameraSolve]
    camera: CameraModel
    provenance: dict
    fixture: dict | None = None

    @property
    def main(self) -> HeadCameraSolve:
        return self.solves.get("corrected", self.solves.get("raw"))

    def improvement_from_correction(self) -> dict | None:
        """Raw minus corrected error against the truth (simulated with a correction model only)."""
        if len(self.solves) < 2 or self.main.truth_error is None:
            return None
        raw, corrected = self.solves["raw"].truth_error, self.solves["corrected"].truth_error
        return {k: raw[k] - corrected[k] for k in raw}

    def to_json(self) -> dict:
        """The ``arreg-head-camera/1`` document."""
        out = {"format": FORMAT, **self.main.to_json(), "camera": self.camera.to_dict(), "provenance": self.provenance}
        if self.fixture is not None:
            out["fixture"] = self.fixture
        improvement = self.improvement_from_correction()
        if improvement is not None:
            out["uncorrected"] = self.solves["raw"].to_json()
            out["improvement_from_correction"] = improvement
        return out

    def save(self, path: PathLike) -> None:
        """Write :meth:`to_json` to ``path`` atomically."""
        write_json(path, self.to_json())


def _error_vs_truth(cam2receiver: np.ndarray, truth: dict | None) -> dict:
    if truth is None:
        return {}
    r = residuals_between(cam2receiver[None], truth["cam2receiver"][None])
    return {"rotation_error_deg": float(r.rotation_deg[0]), "translation_error_mm": float(1000 * r.translation_m[0])}


def solve_station_set(stations: list[Station], camera: CameraModel, refinement: str = "joint",
                      noise: NoiseModel = DEFAULT_NOISE, with_leave_one_out: bool = True,
                      truth: dict | None = None, source: str | None = None) -> HeadCameraSolve:
    """Solve one station set, check it and (with ``truth``) measure its error.

    The leave-one-out check (4 stations or more) refits in pose space per fold: a full bundle
    adjustment per station left out would cost N solves of the slow kind.
    """
    if len(stations) < 3:
        raise InputError(source, None, f"only {len(stations)} stations see >= 2 tags: need at least 3")
    t = np.array([s.receiver2transmitter for s in stations])
    c = np.array([board2cam_pnp(s, camera.K, camera.dist) for s in stations])
    sol = solve_head_camera(stations, camera.K, camera.dist, refinement, noise, c)
    loo = None
    if with_leave_one_out and len(stations) >= 4:
        loo = leave_one_out(stations, camera.K, camera.dist, "pose", noise, c)
    closed = {k: {"rms_px": v["rms_px"], "cam2receiver": pose_to_json(v["cam2receiver"]),
                  **_error_vs_truth(v["cam2receiver"], truth)} for k, v in sol.closed_forms.items()}
    return HeadCameraSolve(sol.cam2receiver, sol.board2transmitter, sol.method, sol.refinement, len(stations),
                           station_warnings(t, c), sol.reprojection_rms_px, board_consistency(t, sol.cam2receiver, c),
                           closed, _error_vs_truth(sol.cam2receiver, truth) if truth is not None else None, loo)


def calibrate_head_camera(stations: HeadCameraStations, refinement: str = "joint",
                          noise: NoiseModel = DEFAULT_NOISE, with_leave_one_out: bool = True, *, seed: int = 0,
                          command: str = "", inputs: Mapping[str, PathLike | None] | None = None,
                          on_solve: Callable[[str, HeadCameraSolve], None] | None = None) -> HeadCameraResult:
    """Solve every station set of ``stations`` (see :func:`solve_station_set`).

    ``seed``, ``command`` and ``inputs`` (files by role) go into the provenance, with the
    stations' own keys. ``on_solve(name, solve)`` is called as each set is solved.
    """
    solves = {}
    for name, found in stations.sets.items():
        solve = solve_station_set(found.stations, stations.camera, refinement, noise, with_leave_one_out,
                                  stations.truth, stations.source)
        solves[name] = dataclasses.replace(solve, tracker_error=found.tracker_error)
        if on_solve is not None:
            on_solve(name, solves[name])
    return HeadCameraResult(solves, stations.camera, {**provenance(command, seed, inputs or {}), **stations.provenance},
                            stations.fixture)
