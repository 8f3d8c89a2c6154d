"""Where a model's samples came from: the input file's hash and its ``key: value`` comments."""
from __future__ import annotations

import os

from arreg.calib.provenance import file_sha256
from arreg.calib.readings_csv import Readings, comment_fields

# Comment keys copied into a model's metadata (the simulator writes at least these).
PROVENANCE_KEYS = ("lab", "seed", "receiver_serial", "transmitter", "session")


def provenance_of(path: str | os.PathLike, readings: Readings) -> dict:
    """Metadata for a model built from the interchange CSV at ``path``."""
    fields = comment_fields(readings.comments)
    out = {"input_file": os.path.basename(os.fspath(path)), "input_sha256": file_sha256(path)}
    out.update({k: fields[k] for k in PROVENANCE_KEYS if k in fields})
    out.setdefault("receiver_serial", "unknown")
    return out


def receiver_serial_mismatch(model_metadata: dict, readings: Readings, path: str | os.PathLike) -> str | None:
    """A warning when ``readings`` (read from ``path``) come from another receiver than the
    model was built for, else None.

    A correction belongs to one receiver's coils: applied to another it is worse than none.
    Either serial being ``unknown`` gives no warning (nothing to compare).
    """
    ours = model_metadata.get("receiver_serial", "unknown")
    theirs = comment_fields(readings.comments).get("receiver_serial", "unknown")
    if "unknown" in (ours, theirs) or ours == theirs:
        return None
    return f"{os.fspath(path)}: receiver_serial {theirs} but the model was built for {ours}"
