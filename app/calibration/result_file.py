"""What a calibration result file carries besides the result: its provenance, and an atomic write."""
from __future__ import annotations

import datetime
import json
import os
from collections.abc import Mapping

from arreg.calib.atomic_write import atomic_write
from arreg.calib.provenance import file_sha256, package_version

PathLike = str | os.PathLike


def provenance(command: str, seed: int, inputs: Mapping[str, PathLike | None]) -> dict:
    """Version, the command line that made the result, its seed, the time, and each input file's hash.

    ``inputs`` names the files the result was made from by role (``video``, ``camera``, ...);
    roles without a file (None, or a folder) are left out.
    """
    files = {role: {"path": os.fspath(path), "sha256": file_sha256(path)}
             for role, path in inputs.items() if path and os.path.isfile(path)}
    return {"arreg": package_version(), "command": command, "seed": seed,
            "created_utc": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
            "inputs": files}


def write_json(path: PathLike, document: dict) -> None:
    """``document`` to ``path`` (indented, one trailing newline), completely or not at all."""
    with atomic_write(path) as handle:
        json.dump(document, handle, indent=2)
        handle.write("\n")
