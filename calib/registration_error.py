"""Registration error of an overlay (Bajura & Neumann 1995; Holloway 1995).

The registration error of a virtual feature is the image displacement between where it
is drawn and where its real counterpart appears. This module measures it in pixels,
converts it to millimetres on the fixture plane, and splits the error of a camera pose
into a part caused by position error and a part caused by orientation error (Holloway's
decomposition: project once with the estimated position and the true orientation, once
with the true position and the estimated orientation).

Camera poses are ``cam2world`` 4x4 transforms; intrinsics are OpenCV ``K`` and ``dist``.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import cv2
import numpy as np
from numpy.typing import ArrayLike

from arreg.calib.transforms import invert_transform, transform_from


@dataclass(frozen=True)
class ErrorStats:
    count: int
    mean: float
    median: float
    max: float

    @classmethod
    def of(cls, values: ArrayLike) -> "ErrorStats":
        v = np.asarray(values, dtype=float).reshape(-1)
        v = v[np.isfinite(v)]
        if len(v) == 0:
            return cls(0, float("nan"), float("nan"), float("nan"))
        return cls(len(v), float(v.mean()), float(np.median(v)), float(v.max()))

    def as_dict(self) -> dict:
        return asdict(self)


def project(points_world: ArrayLike, cam2world: ArrayLike, k: ArrayLike, dist: ArrayLike) -> np.ndarray:
    """Pixel coordinates (N, 2), OpenCV convention, of world points seen by a camera."""
    world2cam = invert_transform(cam2world)
    rvec, _ = cv2.Rodrigues(world2cam[:3, :3])
    px, _ = cv2.projectPoints(np.asarray(points_world, dtype=np.float64).reshape(-1, 1, 3), rvec,
                              world2cam[:3, 3].astype(np.float64), np.asarray(k, dtype=np.float64),
                              np.asarray(dist, dtype=np.float64))
    return px.reshape(-1, 2)


def pixel_displacement(drawn_px: ArrayLike, observed_px: ArrayLike) -> np.ndarray:
    """Length (px) of the displacement between drawn and observed features, (N, 2) -> (N,)."""
    return np.linalg.norm(np.asarray(drawn_px, float) - np.asarray(observed_px, float), axis=-1)


def pixels_to_plane(px: ArrayLike, plane2cam: ArrayLike, k: ArrayLike, dist: ArrayLike) -> np.ndarray:
    """Intersect the rays through pixels (N, 2) with the plane z = 0 of ``plane``; points (N, 3) in plane frame."""
    rays = cv2.undistortPoints(np.asarray(px, np.float64).reshape(-1, 1, 2), np.asarray(k, np.float64),
                               np.asarray(dist, np.float64)).reshape(-1, 2)
    rays = np.column_stack([rays, np.ones(len(rays))])
    cam2plane = invert_transform(plane2cam)
    origin = cam2plane[:3, 3]
    dirs = rays @ cam2plane[:3, :3].T
    with np.errstate(divide="ignore", invalid="ignore"):
        s = -origin[2] / dirs[:, 2]
    s = np.where(s > 0, s, np.nan)  # behind the camera or parallel: no intersection
    return origin + s[:, None] * dirs


def plane_displacement_m(drawn_px: ArrayLike, observed_px: ArrayLike, plane2cam: ArrayLike,
                         k: ArrayLike, dist: ArrayLike) -> np.ndarray:
    """Registration error (m) on the fixture plane: distance between the back-projections."""
    a = pixels_to_plane(drawn_px, plane2cam, k, dist)
    b = pixels_to_plane(observed_px, plane2cam, k, dist)
    return np.linalg.norm(a - b, axis=-1)


def holloway_decomposition(points_world: ArrayLike, cam2world_true: ArrayLike, cam2world_est: ArrayLike,
                           k: ArrayLike, dist: ArrayLike) -> dict[str, np.ndarray]:
    """Per-point pixel error of the estimated pose, and of its position and orientation parts.

    Returns ``total``, ``position`` (estimated position, true orientation) and
    ``orientation`` (true position, estimated orientation), each (N,) pixels.
    """
    t, e = np.asarray(cam2world_true, float), np.asarray(cam2world_est, float)
    truth = project(points_world, t, k, dist)
    pos_only = transform_from(t[:3, :3], e[:3, 3])
    ori_only = transform_from(e[:3, :3], t[:3, 3])
    return {
        "total": pixel_displacement(project(points_world, e, k, dist), truth),
        "position": pixel_displacement(project(points_world, pos_only, k, dist), truth),
        "orientation": pixel_displacement(project(points_world, ori_only, k, dist), truth),
    }
