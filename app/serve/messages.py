"""A pose as an OpenIGTLink TRANSFORM message: metres and (w, x, y, z) in, millimetres out.

OpenIGTLink, PLUS and 3D Slicer put translations in millimetres; arreg works in metres, so
this is the one boundary where the served poses change units. The rotation matrix is written
out in scalar code: for one pose numpy's per-call overhead costs more than the arithmetic
(the service adds latency per reading, see benchmarks/RESULTS.md, ``arreg serve``).
"""
from __future__ import annotations

import numpy as np

from arreg.tracking.igtl.server import transform_message

MM_PER_M = 1000.0


def matrix_mm(position_m, quat_wxyz) -> np.ndarray:
    """The 4x4 ``receiver2transmitter`` transform with its translation in millimetres."""
    x, y, z = position_m.tolist() if isinstance(position_m, np.ndarray) else map(float, position_m)
    w, a, b, c = quat_wxyz.tolist() if isinstance(quat_wxyz, np.ndarray) else map(float, quat_wxyz)
    n = w * w + a * a + b * b + c * c
    s = 2.0 / n if n else 0.0
    return np.array([
        [1 - s * (b * b + c * c), s * (a * b - w * c), s * (a * c + w * b), x * MM_PER_M],
        [s * (a * b + w * c), 1 - s * (a * a + c * c), s * (b * c - w * a), y * MM_PER_M],
        [s * (a * c - w * b), s * (b * c + w * a), 1 - s * (a * a + b * b), z * MM_PER_M],
        [0.0, 0.0, 0.0, 1.0]])


def pose_message(device: str, position_m, quat_wxyz, t_unix_s: float | None) -> bytes:
    """The TRANSFORM message of one pose, header stamped ``t_unix_s`` (seconds since 1970 UTC)."""
    return transform_message(device, matrix_mm(position_m, quat_wxyz), t_unix_s)
