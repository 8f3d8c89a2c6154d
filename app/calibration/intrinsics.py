"""The camera's intrinsics from frames of the tag fixture (what ``arreg calibrate camera`` runs).

Frames come from rendered views of the simulated lab, a video or an image folder
(:func:`rendered_views`, :func:`video_views`, :func:`folder_views`). :func:`calibrate_camera`
detects the fixture's tags in each, calibrates with
:func:`arreg.calib.intrinsics.calibrate_intrinsics`, and in later passes detects again in the
images undistorted with the estimate so far: tag edges are fitted as straight lines, which lens
distortion bends, so the first pass's corners are biased where distortion is strongest.
"""
from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass

import cv2
import numpy as np

from arreg.app.calibration.provenance import PathLike, provenance
from arreg.calib.errors import InputError
from arreg.calib.intrinsics import DIST_MODELS, IntrinsicsResult, calibrate_intrinsics
from arreg.calib.json_output import write_json
from arreg.tracking.camera.model import CameraModel
from arreg.tracking.landmarks.apriltags import TagDetector
from arreg.tracking.landmarks.board_pose import correspondences
from arreg.tracking.landmarks.layout import Fixture

MIN_CORNERS = 8  # a view with fewer detected tag corners says too little about the lens


@dataclass(frozen=True)
class FixtureViews:
    """Images of the fixture (RGB uint8, all one size) and what is known about them.

    ``path`` is the video or image folder (named in errors; None for rendered views), ``count``
    how many images there are when known beforehand, ``truth`` the camera that took them when
    they were rendered.
    """

    images: Iterable[np.ndarray]
    path: str | None = None
    count: int | None = None
    truth: CameraModel | None = None


def rendered_views(fixture: Fixture, n_views: int = 20, seed: int = 0) -> FixtureViews:
    """``n_views`` renders of the fixture by the simulated head rig's camera (its truth beside)."""
    from arreg.app.render.head_rig import HeadRig
    from arreg.app.render.sim_camera import SimulatedCamera

    rig = HeadRig.from_toml()
    sim = SimulatedCamera(rig.camera, fixture, rig.sensor)
    rng = np.random.default_rng(seed)
    views = sim.board_views(n_views, rng, distance_m=(0.35, 0.75), max_tilt_deg=50)
    return FixtureViews((sim.capture(v, rng) for v in views), count=n_views, truth=rig.camera)


def video_views(path: PathLike, every: int = 1) -> FixtureViews:
    """Every ``every``-th frame of a video file (opened now, so a bad file fails before any work)."""
    from arreg.tracking.camera.frame_sources import VideoFileSource

    source = VideoFileSource(path)
    return FixtureViews((f.image for f in source if f.index % every == 0), path=os.fspath(path))


def folder_views(path: PathLike, every: int = 1) -> FixtureViews:
    """Every ``every``-th image of a folder, in name order."""
    from arreg.tracking.camera.frame_sources import ImageFolderSource

    source = ImageFolderSource(path)
    return FixtureViews((f.image for f in source if f.index % every == 0), path=os.fspath(path))


@dataclass(frozen=True)
class CameraResult:
    """What :func:`calibrate_camera` found: the camera model, the fit behind it, and how it was made."""

    camera: CameraModel
    fit: IntrinsicsResult
    dist_model: str
    passes: int
    frames_read: int
    provenance: dict
    truth: CameraModel | None = None
    fixture: dict | None = None  # Fixture.record() of the board the views show

    def focal_error_pct(self) -> list[float] | None:
        """fx and fy error against the truth, percent (None without a truth)."""
        if self.truth is None:
            return None
        return (100 * (np.diag(self.fit.K)[:2] / np.diag(self.truth.K)[:2] - 1)).tolist()

    def to_json(self) -> dict:
        """The intrinsics file: the camera model at the top (``load_camera`` reads it) and under
        ``camera``, the fit's statistics, settings, provenance, the fixture (``{"file", "path",
        "sha256"}``: ``arreg run --calib`` uses that board) and, when simulated, the truth."""
        cam = self.camera.to_dict()
        out = {**cam, "camera": cam, **self.fit.summary(), "dist_model": self.dist_model, "passes": self.passes,
               "frames_read": self.frames_read, "provenance": self.provenance}
        if self.fixture is not None:
            out["fixture"] = self.fixture
        if self.truth is not None:
            out["truth"] = {"camera": self.truth.to_dict(), "focal_error_pct": self.focal_error_pct()}
        return out

    def save(self, path: PathLike) -> None:
        """Write :meth:`to_json` to ``path`` atomically."""
        write_json(path, self.to_json())


def calibrate_camera(views: FixtureViews, fixture: Fixture, dist_model: str = "k1k2p1p2k3", passes: int = 2, *,
                     seed: int = 0, command: str = "", inputs: Mapping[str, PathLike | None] | None = None,
                     on_frame: Callable[[int, int], None] | None = None) -> CameraResult:
    """Detect the fixture in every view, calibrate, and refine over ``passes`` detect+calibrate passes.

    ``dist_model`` is one of :data:`arreg.calib.intrinsics.DIST_MODELS`. ``seed``, ``command``
    and ``inputs`` (files by role) go into the provenance. ``on_frame(frames_read, usable)`` is
    called after each view. Bad or too few views are an :class:`InputError` naming the source.
    """
    if dist_model not in DIST_MODELS:
        raise ValueError(f"unknown distortion model {dist_model!r}: choose from {', '.join(DIST_MODELS)}")
    if passes < 1:
        raise ValueError(f"passes must be >= 1, got {passes}")
    detector = TagDetector()
    grays, obj, img, size, n_frames = [], [], [], None, 0
    for image in views.images:
        n_frames += 1
        size = size or (image.shape[1], image.shape[0])
        if (image.shape[1], image.shape[0]) != size:
            raise InputError(views.path, f"frame {n_frames - 1}", "image size changed")
        gray = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)
        _, o, i = correspondences(detector.detect(gray), fixture)
        if len(o) >= MIN_CORNERS:
            grays.append(gray), obj.append(o), img.append(i)
        if on_frame is not None:
            on_frame(n_frames, len(obj))
    if size is None:
        raise InputError(views.path, None, "no frames")
    try:
        fit = calibrate_intrinsics(obj, img, size, dist_model)
        for _ in range(passes - 1):
            estimate = CameraModel(fit.K, fit.dist, *size)
            pairs = [correspondences(detector.detect(g, estimate), fixture)[1:] for g in grays]
            pairs = [(o, i) for o, i in pairs if len(o) >= MIN_CORNERS]
            fit = calibrate_intrinsics([o for o, _ in pairs], [i for _, i in pairs], size, dist_model)
    except ValueError as exc:
        raise InputError(views.path, None, f"{exc} (of {n_frames} frames)") from None
    return CameraResult(CameraModel(fit.K, fit.dist, *size), fit, dist_model, passes, n_frames,
                        provenance(command, seed, inputs or {}), views.truth, fixture.record())
