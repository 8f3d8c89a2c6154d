"""Camera intrinsics from views of a planar target: ``cv2.calibrateCameraExtended`` (Zhang 2000)
with each parameter's standard deviation.

Input is correspondences only (board points in metres, pixels in OpenCV's convention), so
it works the same for tag corners from rendered frames, real images or video.
"""
from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from arreg.calib.transforms import transform_from

# Order of OpenCV's stdDeviationsIntrinsics.
_STD_NAMES = ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6",
              "s1", "s2", "s3", "s4", "tau_x", "tau_y")
DIST_MODELS = {
    # name: (flags, number of coefficients reported)
    "k1k2": (cv2.CALIB_FIX_K3 | cv2.CALIB_ZERO_TANGENT_DIST, 5),
    "k1k2p1p2": (cv2.CALIB_FIX_K3, 5),
    "k1k2p1p2k3": (0, 5),
    "rational": (cv2.CALIB_RATIONAL_MODEL, 8),
}


@dataclass(frozen=True)
class IntrinsicsResult:
    """Output of :func:`calibrate_intrinsics`.

    Attributes
    ----------
    K : (3, 3) pixels. dist : (5,) or (8,) OpenCV coefficients.
    image_size : (width, height).
    rms_px : overall reprojection RMS, pixels.
    std : standard deviation of each free parameter (``fx``, ``fy``, ``cx``, ``cy``, ``k1``, ...),
        from OpenCV's Jacobian at the solution; fixed parameters are omitted.
    per_view_rms_px : (V,) reprojection RMS of each view used.
    board2cam : (V, 4, 4) the board's pose in each view used, metres.
    views_used : (V,) indices (into the caller's lists) of the views the result is from.
    views_rejected : indices of views dropped as outliers (a mis-detected corner, a blurred view).
    """

    K: np.ndarray
    dist: np.ndarray
    image_size: tuple[int, int]
    rms_px: float
    std: dict[str, float]
    per_view_rms_px: np.ndarray
    board2cam: np.ndarray
    n_points: int
    views_used: tuple[int, ...] = ()
    views_rejected: tuple[int, ...] = ()

    def summary(self) -> dict:
        return {"rms_px": self.rms_px, "std": self.std, "n_views": int(len(self.per_view_rms_px)),
                "n_points": self.n_points, "per_view_rms_px": self.per_view_rms_px.tolist(),
                "views_rejected": list(self.views_rejected)}


def calibrate_intrinsics(object_points: list[np.ndarray], image_points: list[np.ndarray],
                         image_size: tuple[int, int], dist_model: str = "k1k2p1p2k3",
                         min_views: int = 3, min_points: int = 8, outlier_ratio: float | None = 3.0,
                         outlier_floor_px: float = 0.2) -> IntrinsicsResult:
    """Calibrate from V views.

    Parameters
    ----------
    object_points : V arrays (M_v, 3), board points, metres (planar, z = 0).
    image_points : V arrays (M_v, 2), their pixels.
    image_size : (width, height).
    dist_model : one of ``DIST_MODELS`` (``k1k2p1p2k3`` is OpenCV's default five).
    min_views, min_points : views with fewer points are dropped first; then at least
        ``min_views`` must remain.
    outlier_ratio, outlier_floor_px : then, while the worst view's RMS exceeds both
        ``outlier_ratio`` x the median view RMS and ``outlier_floor_px``, that view is dropped
        and the calibration repeated (one mis-detected corner otherwise drags K by pixels; the
        case that showed it is in ``benchmarks/RESULTS.md``). ``None`` keeps all.
    """
    if dist_model not in DIST_MODELS:
        raise ValueError(f"unknown distortion model {dist_model!r}; choose from {', '.join(DIST_MODELS)}")
    if len(object_points) != len(image_points):
        raise ValueError(f"{len(object_points)} object point sets but {len(image_points)} image point sets")
    views = [(n, np.asarray(o, np.float32).reshape(-1, 3), np.asarray(i, np.float32).reshape(-1, 2))
             for n, (o, i) in enumerate(zip(object_points, image_points))]
    for _, o, i in views:
        if len(o) != len(i):
            raise ValueError(f"a view has {len(o)} object points but {len(i)} image points")
    views = [v for v in views if len(v[1]) >= min_points]
    if len(views) < min_views:
        raise ValueError(f"need at least {min_views} views with >= {min_points} points each, got {len(views)}")
    flags, n_dist = DIST_MODELS[dist_model]
    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12)
    rejected = []
    while True:
        obj, img = [v[1] for v in views], [v[2] for v in views]
        rms, k, dist, rvecs, tvecs, std_in, _, per_view = cv2.calibrateCameraExtended(
            obj, img, tuple(int(s) for s in image_size), None, None, flags=flags, criteria=criteria)
        per_view = per_view.ravel()
        worst = int(np.argmax(per_view))
        if (outlier_ratio is None or len(views) <= min_views
                or per_view[worst] <= max(outlier_ratio * np.median(per_view), outlier_floor_px)):
            break
        rejected.append(views.pop(worst)[0])
    std_in = std_in.ravel()
    fixed = set()
    if flags & cv2.CALIB_FIX_K3:
        fixed.add("k3")
    if flags & cv2.CALIB_ZERO_TANGENT_DIST:
        fixed |= {"p1", "p2"}
    n_std = 4 + n_dist
    std = {name: float(s) for name, s in zip(_STD_NAMES[:n_std], std_in[:n_std]) if name not in fixed}
    poses = np.array([transform_from(cv2.Rodrigues(r)[0], t.reshape(3)) for r, t in zip(rvecs, tvecs)])
    return IntrinsicsResult(k, dist.ravel()[:n_dist].copy(), tuple(image_size), float(rms), std,
                            per_view.copy(), poses, int(sum(len(o) for o in obj)),
                            tuple(v[0] for v in views), tuple(sorted(rejected)))
