"""JSON file of the auxiliary transforms (what ``arreg loop calibrate`` writes).

::

    {"receiver2tip":     {"position_m": [x, y, z], "quat_wxyz": [w, x, y, z]},
     "base2transmitter": {"position_m": [x, y, z], "quat_wxyz": [w, x, y, z]}}

``transmitter2base`` may be given instead of ``base2transmitter`` (it is inverted).
Other keys (residuals, provenance) are kept by the writer and ignored by the reader.
"""
from __future__ import annotations

import json
import math
import os

import numpy as np

from arreg.calib.atomic_write import atomic_write
from arreg.calib.auxiliary import AuxiliaryTransforms
from arreg.calib.errors import InputError
from arreg.calib.input_files import load_json
from arreg.calib.readings_csv import QUAT_NORM_TOLERANCE
from arreg.calib.transforms import Pose


def _pose(path, doc: dict, key: str, src: str, dst: str) -> Pose:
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


def load_auxiliary(path: str | os.PathLike) -> AuxiliaryTransforms:
    """Read the auxiliary transforms; :class:`InputError` names the bad field."""
    return parse_auxiliary(load_json(path), path)


def parse_auxiliary(doc, path=None) -> AuxiliaryTransforms:
    """The auxiliary transforms from an already parsed document (a file's, or a journal's meta)."""
    if not isinstance(doc, dict):
        raise InputError(path, None, "must be a JSON object")
    if "receiver2tip" not in doc:
        raise InputError(path, "field receiver2tip", "missing")
    receiver2tip = _pose(path, doc, "receiver2tip", "receiver", "tip")
    if "base2transmitter" in doc:
        base2transmitter = _pose(path, doc, "base2transmitter", "base", "transmitter")
    elif "transmitter2base" in doc:
        base2transmitter = _pose(path, doc, "transmitter2base", "transmitter", "base").inverse()
    else:
        raise InputError(path, "field base2transmitter", "missing (or give transmitter2base)")
    return AuxiliaryTransforms(receiver2tip, base2transmitter)


def pose_json(pose: Pose) -> dict:
    return {"position_m": [float(v) for v in pose.position_m], "quat_wxyz": [float(v) for v in pose.quat_wxyz]}


def save_auxiliary(path: str | os.PathLike, aux: AuxiliaryTransforms, extra: dict | None = None) -> None:
    """Write the auxiliary transforms (plus ``extra`` keys such as residuals) atomically."""
    doc = {"receiver2tip": pose_json(aux.receiver2tip), "base2transmitter": pose_json(aux.base2transmitter)}
    doc.update(extra or {})
    with atomic_write(path, "w", encoding="utf-8") as handle:
        json.dump(doc, handle, indent=2)
        handle.write("\n")
