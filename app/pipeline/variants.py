"""The variants compared side by side, each a way of getting the camera pose for a frame.

Names: ``raw`` (tracker as is), ``truth`` (simulator only), ``vision`` (landmarks only),
``<model>`` (a correction model by its key in ``PipelineConfig.models``: position and
orientation from the table), and ``<base>+vision`` (orientation corrected from landmarks,
position from ``base``; the paper's hybrid is ``lut+vision``) or ``<base>+pnp`` (full pose
refined by PnP seeded by ``base``), where ``base`` is ``raw`` or a model.

Statuses: ``ok``; ``dropout`` / ``no_tracker_data`` (no tracker reading for the frame);
``outside_table`` (the reading lies outside the model's calibrated volume: no correction
exists there, so no pose is reported rather than a silently uncorrected one);
``no_landmarks`` (a vision variant without usable landmarks: the hybrid falls back to the
tracker orientation, PnP and vision give no pose); ``no_truth``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from arreg.app.pipeline.hybrid import Landmarks, hybrid_pose, pnp_pose, vision_pose
from arreg.app.pipeline.tracker_stream import OK, FrameReading
from arreg.calib.transforms import transform_from_pq

MODES = ("vision", "pnp")
# What a real source runs without a correction model: nothing here needs a table.
MODEL_FREE_VARIANTS = ("raw", "raw+vision", "raw+pnp", "vision")
# The simulation's default: the paper's comparison, with the truth beside.
SIM_VARIANTS = ("raw", "lut", "lut+vision", "truth")


@dataclass(frozen=True)
class VariantSpec:
    name: str
    base: str  # raw | truth | vision | model name
    mode: str | None  # None | "vision" | "pnp"


def parse_variant(name: str, model_names) -> VariantSpec:
    """Check a variant name against the models available (ValueError naming the choices)."""
    base, _, mode = name.partition("+")
    known = ["raw", *model_names]
    if name in ("truth", "vision"):
        return VariantSpec(name, name, None)
    if mode and mode not in MODES:
        raise ValueError(f"variant {name!r}: unknown refinement {mode!r} (use +vision or +pnp)")
    if base not in known:
        raise ValueError(f"variant {name!r}: unknown base {base!r} (known: raw, truth, vision, "
                         f"{', '.join(model_names) or 'no models given'})")
    return VariantSpec(name, base, mode or None)


def default_variants(source: str, model_names) -> list[str]:
    """The variants a run compares when none are named: in simulation :data:`SIM_VARIANTS`;
    from a recording or live devices ``raw``, each model and its ``+vision`` hybrid, or, with no
    model at all, :data:`MODEL_FREE_VARIANTS`."""
    if source == "sim":
        return list(SIM_VARIANTS)
    names = list(model_names)
    if not names:
        return list(MODEL_FREE_VARIANTS)
    return ["raw", *(v for m in names for v in (m, f"{m}+vision"))]


def model_bases(names) -> list[str]:
    """The correction models ``names`` (variant names) need, in first-use order: every base that is
    not ``raw``, ``truth`` or ``vision``."""
    out = []
    for name in names:
        base = name.partition("+")[0]
        if base not in ("raw", "truth", "vision") and base not in out:
            out.append(base)
    return out


@dataclass
class VariantPose:
    cam2world: np.ndarray | None
    status: str
    n_landmarks_used: int = 0


class Variants:
    """Camera poses of every variant for one frame.

    Parameters
    ----------
    names : variant names, display order.
    models : loaded correction models by name.
    cam2receiver, board2world : (4, 4).
    """

    def __init__(self, names, models: dict, cam2receiver: np.ndarray, board2world: np.ndarray,
                 camera, fixture):
        self.specs = [parse_variant(n, list(models)) for n in names]
        self.models, self.cam2receiver, self.board2world = models, cam2receiver, board2world
        self.camera, self.fixture = camera, fixture

    @property
    def names(self) -> list[str]:
        return [s.name for s in self.specs]

    def _base_pose(self, base: str, reading: FrameReading) -> VariantPose:
        if reading.status != OK:
            return VariantPose(None, reading.status)
        p, q = reading.position_m, reading.quat_wxyz
        if base != "raw":
            model = self.models[base]
            if not model.inside_one(p):
                return VariantPose(None, "outside_table")
            p, q = model.correct_one(p, q)
        return VariantPose(transform_from_pq(p, q) @ self.cam2receiver, OK)

    def poses(self, reading: FrameReading, landmarks: Landmarks,
              truth_cam2world: np.ndarray | None) -> dict[str, VariantPose]:
        """Poses by variant name for one frame's interpolated tracker reading and landmarks."""
        bases: dict[str, VariantPose] = {}
        out = {}
        n = len(landmarks)
        for s in self.specs:
            if s.base == "truth":
                out[s.name] = VariantPose(truth_cam2world, OK if truth_cam2world is not None else "no_truth")
                continue
            if s.base == "vision":
                pose = vision_pose(landmarks, self.fixture, self.board2world, self.camera)
                out[s.name] = VariantPose(pose, OK if pose is not None else "no_landmarks", n if pose is not None else 0)
                continue
            if s.base not in bases:
                bases[s.base] = self._base_pose(s.base, reading)
            base = bases[s.base]
            if s.mode is None or base.cam2world is None:
                out[s.name] = base
            elif s.mode == "vision":
                pose = hybrid_pose(base.cam2world, landmarks, self.board2world, self.camera)
                out[s.name] = VariantPose(pose, OK if n else "no_landmarks", n)
            else:
                pose = pnp_pose(base.cam2world, landmarks, self.board2world, self.camera)
                out[s.name] = VariantPose(pose, OK if pose is not None else "no_landmarks", n if pose is not None else 0)
        return out
