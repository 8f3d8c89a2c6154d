"""Pinhole camera with OpenCV lens distortion, and its JSON file.

Pixel convention is OpenCV's: ``(u, v) = (0, 0)`` is the centre of the top-left pixel.
The camera frame is OpenCV's: x right, y down, z forward (out of the lens), metres.
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field

import cv2
import numpy as np
from numpy.typing import ArrayLike

from arreg.calib.atomic_write import atomic_write
from arreg.calib.errors import InputError
from arreg.calib.input_files import load_json

FORMAT = "arreg-camera/1"


@dataclass(frozen=True)
class CameraModel:
    """Intrinsics of one camera.

    Parameters
    ----------
    K : shape (3, 3), camera matrix ``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]``, pixels.
    dist : shape (5,) or more, OpenCV distortion ``(k1, k2, p1, p2, k3, ...)``.
    width, height : image size, pixels.
    """

    K: np.ndarray
    dist: np.ndarray = field(default_factory=lambda: np.zeros(5))
    width: int = 640
    height: int = 480

    def __post_init__(self) -> None:
        k = np.asarray(self.K, dtype=float).reshape(3, 3)
        d = np.asarray(self.dist, dtype=float).ravel()
        if d.size not in (4, 5, 8, 12, 14):
            raise ValueError(f"distortion needs 4, 5, 8, 12 or 14 coefficients, got {d.size}")
        if self.width <= 0 or self.height <= 0:
            raise ValueError(f"image size must be positive, got {self.width}x{self.height}")
        object.__setattr__(self, "K", k)
        object.__setattr__(self, "dist", d)

    @classmethod
    def from_fov(cls, width: int, height: int, hfov_deg: float, dist: ArrayLike = (0, 0, 0, 0, 0)) -> "CameraModel":
        """Square pixels, principal point at the image centre, horizontal field of view in degrees."""
        f = 0.5 * width / math.tan(math.radians(hfov_deg) / 2)
        k = np.array([[f, 0, (width - 1) / 2], [0, f, (height - 1) / 2], [0, 0, 1]])
        return cls(k, np.asarray(dist, float), width, height)

    @property
    def size(self) -> tuple[int, int]:
        """``(width, height)`` as OpenCV wants it."""
        return (self.width, self.height)

    @property
    def has_distortion(self) -> bool:
        return bool(np.any(self.dist != 0))

    def project(self, points_cam: ArrayLike) -> np.ndarray:
        """Pixels (N, 2) of points (N, 3) in the camera frame, through ``cv2.projectPoints``."""
        p = np.asarray(points_cam, dtype=float).reshape(-1, 3)
        uv, _ = cv2.projectPoints(p, np.zeros(3), np.zeros(3), self.K, self.dist)
        return uv.reshape(-1, 2)

    def project_from(self, world2cam: ArrayLike, points_world: ArrayLike) -> np.ndarray:
        """Pixels (N, 2) of world points (N, 3) seen from a camera pose ``world2cam`` (4, 4).

        The points are moved into the camera frame with the matrix itself, then projected: a
        Rodrigues vector for ``cv2.projectPoints`` would only be turned back into this matrix."""
        m = np.asarray(world2cam, dtype=float)
        p = np.asarray(points_world, dtype=float).reshape(-1, 3)
        return self.project(p @ m[:3, :3].T + m[:3, 3])

    def to_dict(self) -> dict:
        return {"format": FORMAT, "width": self.width, "height": self.height,
                "K": self.K.tolist(), "dist": self.dist.tolist()}

    @classmethod
    def from_dict(cls, d: dict, path: str | os.PathLike | None = None) -> "CameraModel":
        """Inverse of :meth:`to_dict`; bad content raises :class:`InputError`."""
        if not isinstance(d, dict):
            raise InputError(path, None, "camera file must hold a JSON object")
        for key in ("width", "height", "K", "dist"):
            if key not in d:
                raise InputError(path, f"field {key!r}", "missing")
        k, dist = (_numeric(path, name, d[name]) for name in ("K", "dist"))
        if k.shape != (3, 3) or not np.all(np.isfinite(k)) or k[0, 0] <= 0 or k[1, 1] <= 0:
            raise InputError(path, "field 'K'", f"need a 3x3 matrix with positive focal lengths, got {k.tolist()}")
        if not np.all(np.isfinite(dist)):
            raise InputError(path, "field 'dist'", "not finite")
        if not all(isinstance(d[k_], int) and d[k_] > 0 for k_ in ("width", "height")):
            raise InputError(path, "field 'width'/'height'", "must be positive integers")
        try:
            return cls(k, dist, d["width"], d["height"])
        except ValueError as exc:
            raise InputError(path, "field 'dist'", str(exc)) from None


def _numeric(path, name: str, value) -> np.ndarray:
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(path, f"field {name!r}", f"not numeric: {json.dumps(value)[:40]}") from None


def load_camera(path: str | os.PathLike) -> CameraModel:
    """Read a camera JSON (as written by :func:`save_camera` or ``arreg calibrate camera``).

    Also accepts the intrinsics file ``arreg calibrate camera`` writes (the model sits under
    a ``"camera"`` key there).
    """
    d = load_json(path)
    if isinstance(d, dict) and "camera" in d:
        d = d["camera"]
    return CameraModel.from_dict(d, path)


def save_camera(path: str | os.PathLike, camera: CameraModel, **extra) -> None:
    """Write ``camera`` (plus any JSON-able ``extra`` fields) atomically."""
    with atomic_write(path) as f:
        json.dump({**camera.to_dict(), **extra}, f, indent=2)
        f.write("\n")
