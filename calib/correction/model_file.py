"""One versioned, self-describing file format for every correction method.

A model file is a NumPy ``.npz`` archive (no pickles) holding:

* ``header``: UTF-8 JSON — ``format`` ("arreg-correction"), ``version``, ``method``,
  ``metadata`` (build parameters, grid, provenance: input sha256, sample counts,
  receiver_serial, lab, seed) and ``sha256`` of every array, so a flipped bit is caught;
* the method's arrays (for ``lut``: the grid's corrections, validity mask, counts, weights).

Files are written atomically. :func:`load_model` raises :class:`InputError` for a file
that is not a model, is corrupt, comes from a newer version, or whose arrays do not match
the grid the header describes.
"""
from __future__ import annotations

import hashlib
import io
import json
import os
import zipfile

import numpy as np

from calib.atomic_write import atomic_write
from calib.correction.base import CorrectionModel, method_class
from calib.errors import InputError

FORMAT = "arreg-correction"
VERSION = 1


def _digest(array: np.ndarray) -> str:
    a = np.ascontiguousarray(array)
    return hashlib.sha256(str(a.dtype).encode() + str(a.shape).encode() + a.tobytes()).hexdigest()


def save_model(model: CorrectionModel, path: str | os.PathLike) -> None:
    """Write ``model`` to ``path`` (atomically; the previous file survives any failure)."""
    arrays = {k: np.asarray(v) for k, v in model.to_arrays().items()}
    if "header" in arrays:
        raise ValueError("a method may not name an array 'header'")
    header = {"format": FORMAT, "version": VERSION, "method": model.method, "metadata": model.metadata,
              "sha256": {k: _digest(v) for k, v in arrays.items()}}
    blob = np.frombuffer(json.dumps(header, sort_keys=True, default=float).encode("utf-8"), dtype=np.uint8)
    with atomic_write(path, "wb") as handle:
        np.savez_compressed(handle, header=blob, **arrays)


def _read_archive(path: str | os.PathLike) -> tuple[dict, dict[str, np.ndarray]]:
    try:
        raw = open(path, "rb").read()
    except OSError as exc:
        raise InputError(path, None, f"cannot open: {exc.strerror}") from None
    if not raw.startswith(b"PK"):
        raise InputError(path, "byte 0", "not a correction model file (not an .npz archive)")
    try:
        with np.load(io.BytesIO(raw), allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in npz.files}
    except (zipfile.BadZipFile, ValueError, OSError, EOFError, KeyError) as exc:
        raise InputError(path, None, f"not a readable correction model file (corrupt or truncated: {exc})") from None
    if "header" not in arrays:
        raise InputError(path, None, "not a correction model file: no header")
    try:
        header = json.loads(arrays.pop("header").tobytes().decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(path, "header", f"corrupt JSON: {exc}") from None
    return header, arrays


def load_model(path: str | os.PathLike) -> CorrectionModel:
    """Read a model written by :func:`save_model` (any registered method)."""
    header, arrays = _read_archive(path)
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise InputError(path, "header", f"not a correction model file (format {header.get('format')!r})")
    version = header.get("version")
    if not isinstance(version, int) or version < 1:
        raise InputError(path, "header", f"bad format version {version!r}")
    if version > VERSION:
        raise InputError(path, "header", f"format version {version} is newer than this arreg reads ({VERSION}); "
                                         "upgrade arreg")
    digests = header.get("sha256", {})
    if set(digests) != set(arrays):
        raise InputError(path, "arrays", f"arrays {sorted(arrays)} do not match the header's {sorted(digests)}")
    for name, array in arrays.items():
        if _digest(array) != digests[name]:
            raise InputError(path, f"array {name}", "checksum mismatch (file is corrupt)")
    try:
        cls = method_class(header.get("method"))
        return cls.from_arrays(arrays, header["metadata"])
    except (ValueError, KeyError, TypeError) as exc:
        raise InputError(path, f"method {header.get('method')!r}", str(exc)) from None
