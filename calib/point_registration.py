"""Rigid (optionally similarity) registration of paired point sets: Kabsch / Umeyama.

Used for the Frame-to-Faro calibration of the paper's §3.5: the Faro tip touches the
corners of a square of known size on the wooden Frame; the touched points (Faro base
frame) and the known corners (Frame) give ``frame2base``.

References: Kabsch 1976; Umeyama, "Least-squares estimation of transformation
parameters between two point patterns", IEEE PAMI 13(4), 1991.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from arreg.calib.transforms import transform_from, transform_points


@dataclass(frozen=True)
class PointRegistration:
    """Result of :func:`register_points`.

    Attributes
    ----------
    a2b : shape (4, 4), rigid transform mapping frame-a points into frame b (the scale,
        if estimated, is *not* folded in: ``b ≈ scale * R a + t`` uses ``scale``).
    scale : estimated scale (1.0 for a rigid fit).
    residuals_m : shape (N,), distance of each transformed a-point from its b-point, metres.
    rms_m : root mean square of ``residuals_m``, metres.
    """

    a2b: np.ndarray
    scale: float
    residuals_m: np.ndarray
    rms_m: float


def register_points(points_a: ArrayLike, points_b: ArrayLike, weights: ArrayLike | None = None,
                    with_scale: bool = False) -> PointRegistration:
    """Least-squares ``a2b`` with ``points_b ≈ a2b(points_a)``.

    Parameters
    ----------
    points_a, points_b : shape (N, 3), corresponding points in frames a and b, metres, N >= 3.
    weights : shape (N,), optional non-negative weights.
    with_scale : estimate a uniform scale too (Umeyama); a rigid fit (Kabsch) otherwise.

    Raises
    ------
    ValueError
        Mismatched shapes, fewer than 3 points, non-finite values, or points that are
        collinear (the rotation about their line is then undetermined).
    """
    a = np.asarray(points_a, dtype=float)
    b = np.asarray(points_b, dtype=float)
    if a.ndim != 2 or a.shape[1] != 3 or a.shape != b.shape:
        raise ValueError(f"point sets must both be (N, 3); got {a.shape} and {b.shape}")
    if len(a) < 3:
        raise ValueError(f"need at least 3 point pairs, got {len(a)}")
    if not (np.isfinite(a).all() and np.isfinite(b).all()):
        raise ValueError("point sets contain NaN or inf")
    w = np.ones(len(a)) if weights is None else np.asarray(weights, dtype=float).reshape(-1)
    if w.shape != (len(a),) or (w < 0).any() or w.sum() <= 0:
        raise ValueError("weights must be (N,), non-negative, with a positive sum")
    w = w / w.sum()
    mean_a, mean_b = w @ a, w @ b
    da, db = a - mean_a, b - mean_b
    cov = (db * w[:, None]).T @ da  # Σ w (b - b̄)(a - ā)ᵀ
    u, s, vt = np.linalg.svd(cov)
    extent = np.sqrt(max(w @ np.sum(da * da, axis=1), 0.0))
    if extent == 0 or s[1] <= 1e-9 * max(s[0], 1e-300):
        raise ValueError("points are collinear or coincident: rotation is undetermined")
    # Reflection guard (Umeyama's S): force det(R) = +1.
    d = np.ones(3)
    d[2] = np.sign(np.linalg.det(u) * np.linalg.det(vt)) or 1.0
    r = (u * d) @ vt
    scale = float((s * d).sum() / (w @ np.sum(da * da, axis=1))) if with_scale else 1.0
    t = mean_b - scale * r @ mean_a
    a2b = transform_from(r, t)
    fitted = scale * (a @ r.T) + t if with_scale else transform_points(a2b, a)
    residuals = np.linalg.norm(fitted - b, axis=1)
    return PointRegistration(a2b, scale, residuals, float(np.sqrt(np.mean(residuals ** 2))))


def square_corners(side_m: float, center_m: ArrayLike = (0.0, 0.0, 0.0)) -> np.ndarray:
    """Corners (4, 3) of an axis-aligned square of side ``side_m`` in the z = 0 plane.

    The paper's Frame calibration touches such a square on the underside of the Frame.
    Order: (-,-), (+,-), (+,+), (-,+) counter-clockwise seen from +z.
    """
    h = side_m / 2.0
    corners = np.array([[-h, -h, 0.0], [h, -h, 0.0], [h, h, 0.0], [-h, h, 0.0]])
    return corners + np.asarray(center_m, dtype=float)
