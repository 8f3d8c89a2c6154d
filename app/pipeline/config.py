"""What one pipeline run does: :class:`PipelineConfig`, its TOML/JSON file, the calib folder.

A configuration names the source (simulated lab, recording, live devices), the camera
intrinsics, ``cam2receiver`` (from head-camera calibration), ``board2world`` (where the
fixture is in the transmitter frame), correction models by name, the variants to compare
and the frame count/size/rate. It is resolved when it is made: a camera or transform given
as a file path is read then (a bad file is an error at once, naming it), the value becomes a
:class:`~arreg.tracking.camera.model.CameraModel` or a (4, 4) array, and ``files`` keeps
which file each came from (stored with the results). Correction models stay file names:
:func:`arreg.app.pipeline.models.load_models` reads them (a simulated run fits the ones
without a file).

Variant names (see :mod:`arreg.app.pipeline.variants`): ``raw``, ``truth`` (simulation only),
``vision`` (pose from the landmarks alone), ``<model>`` for any key of ``models``, and
``<base>+vision`` (the paper's hybrid: orientation from landmarks, position from the base)
or ``<base>+pnp`` (full pose refined by PnP seeded by the base), with base ``raw`` or a model.
"""
from __future__ import annotations

import json
import os
import sys
from collections.abc import Callable
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

import numpy as np

from arreg.calib.errors import InputError
from arreg.calib.input_files import load_json, load_toml
from arreg.calib.pose_json import pose_from_json
from arreg.calib.provenance import file_sha256
from arreg.tracking.camera.model import CameraModel, load_camera
from arreg.tracking.landmarks.layout import DEFAULT_FIXTURE, Fixture, load_fixture

SOURCES = ("sim", "recording", "live")
# transform settings read from a head-camera JSON, and the key each has there
TRANSFORM_KEYS = {"cam2receiver": "cam2receiver", "board2world": "board2transmitter"}


@dataclass
class PipelineConfig:
    """One run. Lengths metres, times seconds, angles radians unless named otherwise.

    Parameters
    ----------
    source : "sim" | "recording" | "live".
    lab : simulated lab name or TOML path (sim).
    camera : the intrinsics the pipeline uses (a CameraModel; a camera JSON path, e.g. from
        ``arreg calibrate camera``, or its dict, is read on construction); None in sim = the
        simulator's own camera.
    sim_camera : the simulator's TRUE intrinsics (sim; None = ``hfov_deg`` pinhole at ``size``).
    cam2receiver : (4, 4), or a head-camera JSON path read on construction; None in sim = the
        rig's truth (:class:`arreg.app.pipeline.rig.Rig`; calibrate against that rig for an estimate).
    board2world : (4, 4) fixture pose in the transmitter frame, or a head-camera JSON path (its
        ``board2transmitter``); None in sim = truth.
    models : correction model files by name, e.g. ``{"lut": "lut.npz", "orient": "o.npz"}``;
        in sim, a name without a file gets a quick model of that method (:mod:`arreg.app.pipeline.sim_models`).
    variants : what to compare, in display order; None = :func:`~arreg.app.pipeline.variants.default_variants`
        for the source and models (:meth:`variant_names`).
    n_frames, size, fps : frames to process, (width, height) pixels, frame rate.
    tracker_latency_s : how much later the tracker's clock stamps a pose than the video's
        (the pose for frame time t is read at t + latency); ``None`` = estimate from the data.
    sim_latency_s : the simulator's TRUE tracker latency (sim only).
    trajectory : "fixture" (the rig's head motion looking at the board) or a receiver trajectory CSV.
    rig : the simulated head rig: "pipeline" (:meth:`arreg.app.pipeline.rig.Rig.default`), or "head" /
        a head-rig TOML: the rig ``arreg calibrate head-camera --simulate`` calibrates (its camera,
        bracket, room and board), so that tool's results can be passed as ``camera`` / ``cam2receiver``.
    holdout_tags : tag ids never used for correction, only measured; None = the fixture's own
        (``[tags] holdout`` of its TOML, :attr:`~arreg.tracking.landmarks.layout.Fixture.holdout_tags`).
    fixture : the board the camera looks at (a Fixture; a fixture TOML path is read on
        construction; None = the packaged ``assets/fixtures/board.toml``). A simulated run renders it.
    dropouts : (start_s, duration_s) windows with no tracker records (sim fault injection).
    drop_frames : frame indices the simulated camera never delivers (sim fault injection: the
        frame after each is flagged ``frame_gap``).
    motion_blur_samples : renders averaged per frame over the exposure (1 = none; sim).
    exposure_s : exposure time for motion blur (sim).
    hfov_deg : the simulated camera's horizontal field of view (sim, when ``camera`` is None).
    overlay_samples : MSAA samples of the overlay render. 0 (default): lines snap to whole pixels,
        which costs little since what is measured is the projection of the drawn points, not the
        drawn pixels; 4: smoother lines for viewing, at several times the render cost on a
        software rasteriser (the MSAA resolve; figures in benchmarks/RESULTS.md).
    tag_decimate, tag_threads : AprilTag quad decimation (None = 3 at 640 px wide, scaled) and threads.
    tag_roi : detect tags in the crop the raw tracker pose predicts, whole frame as fallback
        whenever a tag could be lost (:mod:`arreg.app.pipeline.roi`; never used with lens distortion).
        The detector's cost grows with the pixels searched, so the gain grows as the fixture gets
        smaller in the frame (``python -m benchmarks.run pipeline`` measures it). False: always
        the whole frame.
    overlap : detect the tags of frame k+1 on a worker thread while the main thread (which owns
        the GL context) corrects, renders, composites and measures frame k
        (:mod:`arreg.app.pipeline.schedule`). The results are bit-identical to ``False`` (one frame
        after another on one thread). Off by default: in see-through AR latency is registration
        error, and overlap finishes frame k only after frame k+1 has arrived (plus up to a frame
        period with a camera) for a small gain in throughput, and only with an idle second core
        (benchmarks/RESULTS.md). Turn it on to process recordings faster.
    record : write comparison videos and stills; stills : frame indices to save as PNG.
    lossless : what the lossless ``comparison.mkv`` holds (:mod:`arreg.app.pipeline.recording`):
        "auto" (the first ``+vision`` / vision variant's composited frames, unlabelled, at the
        camera's size), a variant name, "grid" (every variant, labelled: about as many times the
        bytes as there are variants) or "none".
    save_source : also save the frames, tracker log and calibration under ``source/`` in the
        output folder, replayable with ``arreg run --video`` (always on for live devices).
    video, tracker_log : recording source; camera_index, port : live source.
    files : setting name -> the file its value was read from (filled on construction).
    """

    source: str = "sim"
    lab: str = "unc-lab"
    camera: CameraModel | None = None
    sim_camera: CameraModel | None = None
    cam2receiver: np.ndarray | None = None
    board2world: np.ndarray | None = None
    models: dict[str, str | None] = field(default_factory=lambda: {"lut": None})
    variants: list[str] | None = None
    n_frames: int = 300
    size: tuple[int, int] = (640, 480)
    fps: float = 30.0
    seed: int = 0
    tracker_latency_s: float | None = 0.0
    sim_latency_s: float = 0.0
    trajectory: str = "fixture"
    rig: str = "pipeline"
    holdout_tags: tuple[int, ...] | None = None
    fixture: Fixture | None = None
    dropouts: list[tuple[float, float]] = field(default_factory=list)
    drop_frames: list[int] = field(default_factory=list)
    max_tracker_gap_s: float = 0.1
    motion_blur_samples: int = 1
    exposure_s: float = 1 / 60
    hfov_deg: float = 60.0
    overlay_samples: int = 0
    tag_decimate: float | None = None
    tag_threads: int = 1
    tag_roi: bool = True
    overlap: bool = False
    record: bool = True
    save_source: bool = False
    stills: list[int] = field(default_factory=list)
    lossless: str = "auto"
    video: str | None = None
    tracker_log: str | None = None
    camera_index: int | None = None
    port: str | None = None
    files: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.source not in SOURCES:
            raise ValueError(f"source must be one of {SOURCES}, got {self.source!r}")
        if self.n_frames < 1:
            raise ValueError(f"n_frames must be >= 1, got {self.n_frames}")
        w, h = self.size
        if w < 64 or h < 48:
            raise ValueError(f"size too small: {w}x{h}")
        if self.variants is not None:
            self.variants = list(self.variants)
            if not self.variants:
                raise ValueError("no variants to run")
        if self.fps <= 0:
            raise ValueError(f"fps must be positive, got {self.fps}")
        self.size = (int(w), int(h))
        self.dropouts = [(float(a), float(b)) for a, b in self.dropouts]
        self.drop_frames = sorted({int(i) for i in self.drop_frames})
        self.files = dict(self.files)
        for name in ("camera", "sim_camera"):
            value = getattr(self, name)
            if isinstance(value, (str, os.PathLike)):
                self.files[name] = os.fspath(value)
                setattr(self, name, load_camera(value))
            elif isinstance(value, dict):
                setattr(self, name, CameraModel.from_dict(value))
        for name, key in TRANSFORM_KEYS.items():
            value = getattr(self, name)
            if isinstance(value, (str, os.PathLike)):
                self.files[name] = os.fspath(value)
                setattr(self, name, load_transform(value, key))
            elif value is not None:
                setattr(self, name, rigid_transform(value, None, name))
        if self.fixture is None:
            self.fixture = load_fixture(DEFAULT_FIXTURE)
        elif isinstance(self.fixture, (str, os.PathLike)):
            self.files["fixture"] = os.fspath(self.fixture)
            self.fixture = load_fixture(self.fixture)
        elif not isinstance(self.fixture, Fixture):
            raise TypeError(f"fixture must be a Fixture or a TOML path, got {type(self.fixture).__name__}")
        if self.holdout_tags is not None:
            self.holdout_tags = tuple(int(t) for t in self.holdout_tags)
            missing = [t for t in self.holdout_tags if t not in self.fixture.tag_centres_m]
            if missing:
                raise InputError(None, "holdout_tags", f"tag {missing[0]} is not on the board "
                                 f"{os.path.basename(self.fixture.source)} (its tags: {self.fixture.tag_ids})")

    def variant_names(self) -> list[str]:
        """The variants this run compares: :attr:`variants`, or the default for the source and models."""
        from arreg.app.pipeline.variants import default_variants

        if self.variants is not None:
            return list(self.variants)
        return default_variants(self.source, [n for n, p in self.models.items() if p or self.source == "sim"])

    def held_out_tags(self) -> tuple[int, ...]:
        """The tags measured, never used for correction: :attr:`holdout_tags`, or the fixture's."""
        return self.holdout_tags if self.holdout_tags is not None else self.fixture.holdout_tags

    @classmethod
    def simulated(cls, lab: str = "unc-lab", camera=None, cam2receiver=None, models=None, **kwargs) -> "PipelineConfig":
        """The simulated-lab configuration (rendered frames + the FOB emulator on ``lab``)."""
        return cls(source="sim", lab=str(lab), camera=camera, cam2receiver=cam2receiver,
                   models=dict(models) if models is not None else {"lut": None}, **kwargs)

    def with_(self, **changes) -> "PipelineConfig":
        """A copy with ``changes``; a changed setting forgets the file its old value came from."""
        files = {k: v for k, v in self.files.items() if k not in changes}
        return replace(self, **{"files": files, **changes})

    def to_dict(self) -> dict:
        """JSON-able (arrays as lists, a CameraModel as its dict); ``files`` says where they came from."""
        out = {}
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, CameraModel):
                v = v.to_dict()
            elif isinstance(v, Fixture):  # the TOML it came from; None for the packaged board
                v = self.files.get("fixture") or (None if v.source == os.fspath(DEFAULT_FIXTURE) else v.source)
            elif isinstance(v, np.ndarray):
                v = v.tolist()
            elif isinstance(v, tuple):
                v = list(v)
            out[f.name] = v
        return out


def _from_mapping(d: dict, path) -> PipelineConfig:
    if not isinstance(d, dict):
        raise InputError(path, None, "pipeline configuration must be a table/object")
    known = {f.name for f in fields(PipelineConfig)}
    unknown = sorted(set(d) - known)
    if unknown:
        raise InputError(path, f"key {unknown[0]!r}", f"unknown pipeline setting (known: {', '.join(sorted(known))})")
    d = dict(d)
    for key in ("camera", "sim_camera"):
        if isinstance(d.get(key), dict):
            d[key] = CameraModel.from_dict(d[key], path)
    if isinstance(d.get("fixture"), dict):  # the record registration.json's "config" holds
        d["fixture"] = d["fixture"].get("path")
    for key in TRANSFORM_KEYS:
        if isinstance(d.get(key), list):
            d[key] = rigid_transform(d[key], path, key)
    if "size" in d:
        d["size"] = parse_size(d["size"], path)
    try:
        return PipelineConfig(**d)
    except InputError:
        raise  # a file the configuration names: the error names that file
    except (TypeError, ValueError) as exc:
        raise InputError(path, None, str(exc)) from None


def load_config(path: str | os.PathLike) -> PipelineConfig:
    """A configuration from a ``.toml`` or ``.json`` file (keys as :class:`PipelineConfig`)."""
    path = Path(path)
    return _from_mapping(load_toml(path) if path.suffix == ".toml" else load_json(path), path)


def parse_size(value, path=None) -> tuple[int, int]:
    """``"640x480"`` or ``[640, 480]`` -> ``(640, 480)``."""
    try:
        if isinstance(value, str):
            w, h = value.lower().split("x")
            return int(w), int(h)
        w, h = value
        return int(w), int(h)
    except (ValueError, TypeError):
        raise InputError(path, "size", f"expected WIDTHxHEIGHT, got {value!r}") from None


def rigid_transform(value, path, where: str) -> np.ndarray:
    """``value`` as a (4, 4) rigid transform; InputError naming ``path`` and ``where`` otherwise."""
    try:
        m = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(path, where, "not a numeric 4x4 matrix") from None
    if m.shape != (4, 4) or not np.all(np.isfinite(m)):
        raise InputError(path, where, f"expected a finite 4x4 matrix, got shape {m.shape}")
    r = m[:3, :3]
    if not np.allclose(r @ r.T, np.eye(3), atol=1e-4) or np.linalg.det(r) < 0 or not np.allclose(m[3], [0, 0, 0, 1]):
        raise InputError(path, where, "not a rigid transform (rotation part not orthonormal)")
    return m


def load_transform(path: str | os.PathLike, key: str) -> np.ndarray:
    """The (4, 4) transform ``key`` (e.g. ``cam2receiver``) of a JSON file in the one pose shape
    (:mod:`arreg.calib.pose_json`), such as ``arreg calibrate head-camera``'s result."""
    src, _, dst = key.partition("2")
    return pose_from_json(load_json(path), key, src, dst, path).as_matrix()


def _stderr_warning(line: str) -> None:
    print(f"arreg: warning: {line}", file=sys.stderr)


def resolve_calib_dir(config: PipelineConfig, calib_dir: str | os.PathLike,
                      warn: Callable[[str], None] = _stderr_warning) -> PipelineConfig:
    """Fill camera / cam2receiver / board2world / models / fixture from a calibration folder:
    ``head_camera.json`` (``arreg calibrate head-camera``: ``cam2receiver``,
    ``board2transmitter`` and the camera it used), ``camera.json`` (intrinsics; overrides the
    one inside ``head_camera.json``), and every ``*.npz`` correction model (named by file stem;
    none is fine: the model-free variants need none, and a variant that names a missing model
    is an error naming the folder, :func:`arreg.app.pipeline.models.load_models`).

    The fixture is the one these files were made with (:func:`calib_fixture`) unless the
    configuration names one (``--fixture``); ``warn`` gets one line when the two differ."""
    d = Path(calib_dir)
    if not d.is_dir():
        raise InputError(d, None, "no such calibration folder")
    head = d / "head_camera.json"
    if not head.is_file():
        raise InputError(head, None, "missing (result of 'arreg calibrate head-camera')")
    camera = d / "camera.json" if (d / "camera.json").is_file() else head
    if camera == head and "camera" not in load_json(head):
        raise InputError(d / "camera.json", None, "missing (camera intrinsics from 'arreg calibrate camera')")
    models = {**{n: p for n, p in config.models.items() if p}, **{p.stem: str(p) for p in sorted(d.glob("*.npz"))}}
    changes = {"camera": str(camera), "cam2receiver": str(head), "board2world": str(head), "models": models}
    fixture = calib_fixture(config, [head, camera], warn)
    if fixture is not None:
        changes["fixture"] = fixture
    out = config.with_(**changes)
    out.files["calib"] = str(d)
    return out


def recorded_fixture(path: str | os.PathLike) -> dict | None:
    """The ``fixture`` record (``{"file", "path", "sha256"}``) of a calibration result, or None
    for a file without one (made before results recorded their fixture: on the packaged board)."""
    doc = load_json(path)
    rec = doc.get("fixture") if isinstance(doc, dict) else None
    if rec is None:
        return None
    if not (isinstance(rec, dict) and isinstance(rec.get("path"), str) and isinstance(rec.get("sha256"), str)):
        raise InputError(path, "fixture", 'expected {"file": NAME, "path": ABS, "sha256": HEX}')
    return rec


def calib_fixture(config: PipelineConfig, results: list[Path], warn: Callable[[str], None]) -> str | None:
    """The fixture TOML a run on these calibration ``results`` should use, or None to keep the
    configuration's: the one it names (``config.files["fixture"]``, e.g. ``--fixture``) wins, with
    one warning when it is not the recorded one (sha256); else the first recorded one (an error
    when its file is gone); results without a record keep the configuration's fixture."""
    recs = [(p, r) for p in dict.fromkeys(results) if (r := recorded_fixture(p)) is not None]
    if len(recs) == 2 and recs[0][1]["sha256"] != recs[1][1]["sha256"]:
        warn(f"{recs[0][0]} was made with fixture {recs[0][1]['path']} but {recs[1][0]} with "
             f"{recs[1][1]['path']} (sha256 differ); using the first")
    if not recs:
        return None
    where, rec = recs[0]
    given = config.files.get("fixture")
    if given is not None:
        if config.fixture.sha256 != rec["sha256"]:
            warn(f"fixture {given} is not {rec['path']}, the one {where} was made with (sha256 differ); using {given}")
        return None
    if not os.path.isfile(rec["path"]):
        raise InputError(where, "fixture", f"recorded fixture {rec['path']} no longer exists (give --fixture TOML)")
    if file_sha256(rec["path"]) != rec["sha256"]:
        warn(f"fixture {rec['path']} changed since {where} was made with it (sha256 differ)")
    return rec["path"]


def check_camera_size(camera: CameraModel, size: tuple[int, int], origin: str | None = None) -> CameraModel:
    """``camera`` when its image size is ``size`` (width, height); InputError naming ``origin`` otherwise."""
    if camera.size != tuple(size):
        raise InputError(origin, "size", f"camera intrinsics are for {camera.width}x{camera.height}, "
                                         f"frames are {size[0]}x{size[1]}")
    return camera


def config_summary(config: PipelineConfig) -> dict:
    """The configuration as stored in ``registration.json`` (arrays as lists; the fixture as its
    record ``{"file", "path", "sha256"}``; variants and hold-out tags as used, defaults resolved)."""
    d = config.to_dict()
    d["variants"], d["holdout_tags"] = config.variant_names(), list(config.held_out_tags())
    d["fixture"] = config.fixture.record()
    return json.loads(json.dumps(d))
