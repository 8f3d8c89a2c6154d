"""Estimating the transformation loop's auxiliary transforms from data (paper §3.5).

The loop: ``receiver2transmitter_i = base2transmitter · tip2base_i · receiver2tip``.
The truth tracker gives ``tip2base_i``; the FOB gives ``receiver2transmitter_i`` (distorted,
least so near the transmitter). Two procedures estimate ``receiver2tip`` and
``base2transmitter``:

* ``"hand-eye"`` (default): solve ``A_i X = Y B_i`` with ``A_i = tip2base_i``,
  ``X = receiver2tip``, ``Y = transmitter2base``, ``B_i = receiver2transmitter_i``
  (:func:`arreg.calib.hand_eye.solve_ax_yb`) on the poses nearest the transmitter;
* ``"paper"``: the paper's route — ``frame2base`` from touching a known square with the arm
  tip (:func:`arreg.calib.point_registration.register_points`), ``frame2transmitter`` from FOB
  readings of the same square, so ``base2transmitter = frame2transmitter · base2frame``;
  then ``receiver2tip`` is the average of the per-pose loop closures near the transmitter.

Both report the per-pose residuals of the loop equation. :func:`recalibrate_corrected`
is the paper's future-work idea: re-run the estimate with LUT-corrected FOB readings.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from numpy.typing import ArrayLike

from arreg.calib.auxiliary import AuxiliaryTransforms
from arreg.calib.averaging import average_rotation_matrices
from arreg.calib.frame_graph import FrameGraph
from arreg.calib.hand_eye import Residuals, residuals_between, solve_ax_yb
from arreg.calib.point_registration import PointRegistration, register_points
from arreg.calib.transforms import Pose, invert_transform, transform_from

PROCEDURES = ("hand-eye", "paper")
LOOP = ("receiver", "tip", "base", "transmitter")


@dataclass(frozen=True)
class LoopCalibration:
    """Estimated auxiliary transforms and how well they close the loop.

    Attributes
    ----------
    aux : the estimated ``receiver2tip`` and ``base2transmitter``.
    residuals : per used pose, ``base2transmitter·tip2base_i·receiver2tip`` vs the FOB's
        ``receiver2transmitter_i`` (rotation_deg, translation_m).
    used : indices of the poses that entered the estimate (nearest the transmitter).
    procedure : ``"hand-eye"`` or ``"paper"``.
    frame2base : the square-touch registration (``"paper"`` procedure only).
    frame2transmitter : the FOB square registration (``"paper"`` procedure only).
    """

    aux: AuxiliaryTransforms
    residuals: Residuals
    used: np.ndarray
    procedure: str
    frame2base: PointRegistration | None = None
    frame2transmitter: PointRegistration | None = None

    def graph(self) -> FrameGraph:
        """The loop's fixed transforms (plus ``frame`` when known) as a :class:`FrameGraph`."""
        g = (FrameGraph().add("receiver", "tip", self.aux.receiver2tip)
             .add("base", "transmitter", self.aux.base2transmitter))
        if self.frame2base is not None:
            g.add("frame", "base", self.frame2base.a2b)
        return g


def nearest_to_transmitter(receiver2transmitter: ArrayLike, count: int | None = None,
                           max_distance_m: float | None = None) -> np.ndarray:
    """Indices of poses whose measured receiver is nearest the transmitter (least distorted).

    ``count`` keeps the nearest ``count``; ``max_distance_m`` keeps those within that range;
    both together keep the nearest ``count`` within range. Sorted by distance.
    """
    d = np.linalg.norm(np.asarray(receiver2transmitter, float)[:, :3, 3], axis=1)
    order = np.argsort(d, kind="stable")
    if max_distance_m is not None:
        order = order[d[order] <= max_distance_m]
    return order if count is None else order[:count]


def _checked(tip2base: ArrayLike, receiver2transmitter: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    a = np.asarray(tip2base, dtype=float)
    b = np.asarray(receiver2transmitter, dtype=float)
    if a.ndim != 3 or a.shape[1:] != (4, 4) or a.shape != b.shape:
        raise ValueError(f"tip2base and receiver2transmitter must both be (N, 4, 4); got {a.shape} and {b.shape}")
    if not (np.isfinite(a).all() and np.isfinite(b).all()):
        raise ValueError("poses contain NaN or inf")
    return a, b


def loop_residuals(aux: AuxiliaryTransforms, tip2base: np.ndarray, receiver2transmitter: np.ndarray) -> Residuals:
    """Per pose, the truth closed through ``aux`` against the FOB's reading."""
    return residuals_between(aux.receiver2transmitter(tip2base), receiver2transmitter)


def calibrate_hand_eye_loop(tip2base: ArrayLike, receiver2transmitter: ArrayLike, count: int | None = 200,
                            max_distance_m: float | None = None, method: str = "auto") -> LoopCalibration:
    """``receiver2tip`` and ``base2transmitter`` by AX = YB on the poses nearest the transmitter.

    Parameters
    ----------
    tip2base : shape (N, 4, 4), truth tracker readings (averaged per sample), metres.
    receiver2transmitter : shape (N, 4, 4), FOB readings of the same samples, metres.
    count, max_distance_m : which poses to use (see :func:`nearest_to_transmitter`).
    method : passed to :func:`arreg.calib.hand_eye.solve_ax_yb` (``shah``, ``li``, ``lsq``, ``auto``).
    """
    a, b = _checked(tip2base, receiver2transmitter)
    used = nearest_to_transmitter(b, count, max_distance_m)
    if len(used) < 3:
        raise ValueError(f"need at least 3 poses near the transmitter, got {len(used)}")
    x, y, _ = solve_ax_yb(a[used], b[used], method=method)
    aux = AuxiliaryTransforms(Pose.from_matrix(x, "receiver", "tip"),
                              Pose.from_matrix(invert_transform(y), "base", "transmitter"))
    return LoopCalibration(aux, loop_residuals(aux, a[used], b[used]), used, "hand-eye")


def calibrate_paper_loop(tip2base: ArrayLike, receiver2transmitter: ArrayLike, square_frame_m: ArrayLike,
                         square_touched_base_m: ArrayLike, square_fob_transmitter_m: ArrayLike,
                         count: int | None = 200, max_distance_m: float | None = None) -> LoopCalibration:
    """The paper's procedure: Frame-to-Faro and Frame-to-FOB from a square, then the rod.

    Parameters
    ----------
    square_frame_m : shape (K, 3), the square's corners in the Frame, metres (K >= 3).
    square_touched_base_m : shape (K, 3), the arm tip touching them (Faro base frame).
    square_fob_transmitter_m : shape (K, 3), the FOB receiver's centre at them (transmitter frame).
    """
    a, b = _checked(tip2base, receiver2transmitter)
    frame2base = register_points(square_frame_m, square_touched_base_m)
    frame2transmitter = register_points(square_frame_m, square_fob_transmitter_m)
    base2transmitter = frame2transmitter.a2b @ invert_transform(frame2base.a2b)
    used = nearest_to_transmitter(b, count, max_distance_m)
    if len(used) < 1:
        raise ValueError("no poses near the transmitter")
    # Each pose closes the loop for its own receiver2tip; their average is the rod estimate.
    per_pose = invert_transform(base2transmitter @ a[used]) @ b[used]
    receiver2tip = transform_from(average_rotation_matrices(per_pose[:, :3, :3]), per_pose[:, :3, 3].mean(axis=0))
    aux = AuxiliaryTransforms(Pose.from_matrix(receiver2tip, "receiver", "tip"),
                              Pose.from_matrix(base2transmitter, "base", "transmitter"))
    return LoopCalibration(aux, loop_residuals(aux, a[used], b[used]), used, "paper", frame2base, frame2transmitter)


def recalibrate_corrected(tip2base: ArrayLike, receiver2transmitter: ArrayLike,
                          correct: Callable[[np.ndarray], np.ndarray], **kwargs) -> LoopCalibration:
    """The paper's future-work option: hand-eye loop calibration on corrected FOB readings.

    ``correct`` maps (N, 4, 4) measured ``receiver2transmitter`` to corrected ones (e.g. a
    look-up table built with the first-pass auxiliary transforms).
    """
    a, b = _checked(tip2base, receiver2transmitter)
    return calibrate_hand_eye_loop(a, np.asarray(correct(b), dtype=float), **kwargs)


def pivot_calibration(local2world: ArrayLike) -> tuple[np.ndarray, np.ndarray, float]:
    """A point fixed in a moving body and in the world, from poses rotating about it.

    The paper found the receiver's centre from readings in a small volume; the standard
    form is a pivot: ``R_i p_local + t_i = p_world`` for all i, solved by linear least squares.

    Returns ``(p_local (3,), p_world (3,), rms_m)``; needs >= 3 poses with distinct rotations.
    """
    m = np.asarray(local2world, dtype=float)
    if m.ndim != 3 or m.shape[1:] != (4, 4) or len(m) < 3:
        raise ValueError(f"need a (N >= 3, 4, 4) stack of poses, got {m.shape}")
    n = len(m)
    lhs = np.concatenate([m[:, :3, :3], -np.broadcast_to(np.eye(3), (n, 3, 3))], axis=2).reshape(3 * n, 6)
    rhs = -m[:, :3, 3].reshape(-1)
    sol, _, rank, _ = np.linalg.lstsq(lhs, rhs, rcond=None)
    if rank < 6:
        raise ValueError("poses do not rotate about enough axes to locate the pivot")
    rms = float(np.sqrt(np.mean((lhs @ sol - rhs) ** 2) * 3))
    return sol[:3], sol[3:], rms
