"""JSON file of the auxiliary transforms (what ``arreg loop calibrate`` writes).

::

    {"receiver2tip":     {"position_m": [x, y, z], "quat_wxyz": [w, x, y, z], ...},
     "base2transmitter": {"position_m": [x, y, z], "quat_wxyz": [w, x, y, z], ...}}

Each pose in the one pose shape (:mod:`arreg.calib.pose_json`).

``transmitter2base`` may be given instead of ``base2transmitter`` (it is inverted).
Other keys (residuals, provenance) are kept by the writer and ignored by the reader.
"""
from __future__ import annotations

import json
import os

from arreg.calib.atomic_write import atomic_write
from arreg.calib.auxiliary import AuxiliaryTransforms
from arreg.calib.errors import InputError
from arreg.calib.input_files import load_json
from arreg.calib.pose_json import pose_from_json, pose_to_json


def load_auxiliary(path: str | os.PathLike) -> AuxiliaryTransforms:
    """Read the auxiliary transforms; :class:`InputError` names the bad field."""
    return parse_auxiliary(load_json(path), path)


def parse_auxiliary(doc, path=None) -> AuxiliaryTransforms:
    """The auxiliary transforms from an already parsed document (a file's, or a journal's meta)."""
    if not isinstance(doc, dict):
        raise InputError(path, None, "must be a JSON object")
    if "receiver2tip" not in doc:
        raise InputError(path, "field receiver2tip", "missing")
    receiver2tip = pose_from_json(doc, "receiver2tip", "receiver", "tip", path)
    if "base2transmitter" in doc:
        base2transmitter = pose_from_json(doc, "base2transmitter", "base", "transmitter", path)
    elif "transmitter2base" in doc:
        base2transmitter = pose_from_json(doc, "transmitter2base", "transmitter", "base", path).inverse()
    else:
        raise InputError(path, "field base2transmitter", "missing (or give transmitter2base)")
    return AuxiliaryTransforms(receiver2tip, base2transmitter)


def aux_to_json(aux: AuxiliaryTransforms) -> dict:
    """The two transforms in the file's shape (:mod:`arreg.calib.pose_json`)."""
    return {"receiver2tip": pose_to_json(aux.receiver2tip), "base2transmitter": pose_to_json(aux.base2transmitter)}


def save_auxiliary(path: str | os.PathLike, aux: AuxiliaryTransforms, extra: dict | None = None) -> None:
    """Write the auxiliary transforms (plus ``extra`` keys such as residuals) atomically."""
    doc = aux_to_json(aux)
    doc.update(extra or {})
    with atomic_write(path, "w", encoding="utf-8") as handle:
        json.dump(doc, handle, indent=2)
        handle.write("\n")
