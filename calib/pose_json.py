"""The one JSON shape of a pose, written and read everywhere arreg stores a transform.

::

    {"position_m": [x, y, z], "quat_wxyz": [w, x, y, z],
     "matrix": [[...4x4...]], "euler_zyx_deg": [azimuth, elevation, roll]}

``position_m`` and ``quat_wxyz`` (scalar first) are the pose; ``matrix`` and
``euler_zyx_deg`` are derived from them for readers of the file and are ignored when it is
read back. The files that hold poses (auxiliary transforms, head-camera calibration) name
each one by its frames, e.g. ``{"cam2receiver": {...}, "board2transmitter": {...}}``.
"""
from __future__ import annotations

import math
import os

import numpy as np

from arreg.calib import rotations as rot
from arreg.calib.errors import InputError
from arreg.calib.readings_csv import QUAT_NORM_TOLERANCE
from arreg.calib.transforms import Pose, pq_from_transform, transform_from_pq


def pose_to_json(a2b: Pose | np.ndarray) -> dict:
    """The JSON object of a :class:`~arreg.calib.transforms.Pose` or a (4, 4) transform."""
    if isinstance(a2b, Pose):
        p, q = a2b.position_m, a2b.quat_wxyz
    else:
        p, q = pq_from_transform(np.asarray(a2b, float))
    return {"position_m": [float(v) for v in p], "quat_wxyz": [float(v) for v in q],
            "matrix": transform_from_pq(p, q).tolist(),
            "euler_zyx_deg": [float(v) for v in np.degrees(rot.euler_zyx_from_quat(q))]}


def pose_from_json(doc, key: str, src: str, dst: str, path: str | os.PathLike | None = None) -> Pose:
    """The pose ``doc[key]`` (``src`` to ``dst``); :class:`InputError` names the file and field."""
    if not isinstance(doc, dict) or key not in doc:
        raise InputError(path, f"field {key}", "missing")
    entry = doc[key]
    if not isinstance(entry, dict):
        raise InputError(path, f"field {key}", "must be an object with position_m and quat_wxyz")
    values = {}
    for field, size in (("position_m", 3), ("quat_wxyz", 4)):
        v = entry.get(field)
        if not isinstance(v, list) or len(v) != size or not all(isinstance(c, (int, float)) for c in v):
            raise InputError(path, f"field {key}.{field}", f"must be a list of {size} numbers")
        if not all(math.isfinite(c) for c in v):
            raise InputError(path, f"field {key}.{field}", "contains NaN or inf")
        values[field] = np.asarray(v, dtype=float)
    norm = float(np.linalg.norm(values["quat_wxyz"]))
    if abs(norm - 1.0) > QUAT_NORM_TOLERANCE:
        raise InputError(path, f"field {key}.quat_wxyz", f"quaternion norm {norm:.6f} is not 1")
    return Pose(values["position_m"], values["quat_wxyz"], src, dst)
