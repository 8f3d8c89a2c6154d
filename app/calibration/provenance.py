"""Where a calibration result came from: the version, the command line, the seed, the time, the inputs' hashes."""
from __future__ import annotations

import datetime
import os
from collections.abc import Mapping

from arreg.calib.provenance import file_sha256, package_version

PathLike = str | os.PathLike


def provenance(command: str, seed: int, inputs: Mapping[str, PathLike | None]) -> dict:
    """The ``provenance`` block of a result file.

    ``command`` is the ``arreg`` command line that makes the result; ``inputs`` names the files
    it was made from by role (``video``, ``camera``, ...), and roles without a file (None, or a
    folder) are left out.
    """
    files = {role: {"path": os.fspath(path), "sha256": file_sha256(path)}
             for role, path in inputs.items() if path and os.path.isfile(path)}
    return {"arreg": package_version(), "command": command, "seed": seed,
            "created_utc": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
            "inputs": files}
