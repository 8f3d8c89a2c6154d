"""One versioned, self-describing file format for every correction method.

A model file is a NumPy ``.npz`` archive (no pickles) holding:

* ``header``: UTF-8 JSON — ``format`` ("arreg-correction"), ``version``, ``method``,
  ``metadata`` (build parameters, grid, provenance: input sha256, sample counts,
  receiver_serial, lab, seed) and ``sha256`` of every array, so a flipped bit is caught;
* the method's arrays (for ``lut``: the grid's corrections, validity mask, counts, weights);
* version 2: the model's error bound (:mod:`arreg.calib.correction.error_bound`), its arrays
  named ``bound_*`` and its metadata in the header field ``bound`` (absent: no bound). A
  version-1 file loads with ``model.bound`` None.

Files are written atomically. :func:`load_model` raises :class:`InputError` for a file
that is not a model, is corrupt, comes from a newer version, or whose arrays do not match
the grid the header describes.
"""
from __future__ import annotations

import hashlib
import io
import json
import os
import re

import numpy as np

from arreg.calib.atomic_write import atomic_write
from arreg.calib.correction.base import CorrectionModel
from arreg.calib.correction.error_bound import PREFIX as BOUND_PREFIX, ErrorBound
from arreg.calib.correction.registry import method_class
from arreg.calib.errors import InputError

FORMAT = "arreg-correction"
VERSION = 2  # 2: the error bound (bound_* arrays, header field bound)


def array_digest(array: np.ndarray) -> str:
    a = np.ascontiguousarray(array)
    return hashlib.sha256(str(a.dtype).encode() + str(a.shape).encode() + a.tobytes()).hexdigest()


def save_model(model: CorrectionModel, path: str | os.PathLike) -> None:
    """Write ``model`` to ``path`` (atomically; the previous file survives any failure)."""
    arrays = {k: np.asarray(v) for k, v in model.to_arrays().items()}
    if "header" in arrays or any(k.startswith(BOUND_PREFIX) for k in arrays):
        raise ValueError(f"a method may not name an array 'header' or '{BOUND_PREFIX}...'")
    header = {"format": FORMAT, "version": VERSION, "method": model.method, "metadata": model.metadata}
    if model.bound is not None:
        arrays.update({k: np.asarray(v) for k, v in model.bound.to_arrays().items()})
        header["bound"] = model.bound.metadata
    header["sha256"] = {k: array_digest(v) for k, v in arrays.items()}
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
    except Exception as exc:  # noqa: BLE001
        # Corrupt bytes reach zipfile, zlib and numpy's .npy header parser, which raise anything
        # from BadZipFile and zlib.error to NotImplementedError (a flipped compression flag) and
        # SyntaxError / tokenize errors (a damaged header dict): all of them mean a corrupt file.
        # The place named is the end: a zip's directory sits there, so a cut-short file fails there.
        raise InputError(path, f"byte {len(raw)}", f"corrupt or truncated .npz archive ({_one_line(exc)})") from None
    if "header" not in arrays:
        raise InputError(path, "array header", "missing: not a correction model file (no header)")
    try:
        header = json.loads(arrays.pop("header").tobytes().decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(path, "array header", f"corrupt JSON: {_one_line(exc)}") from None
    if not isinstance(header, dict):
        raise InputError(path, "array header", "must be a JSON object")
    return header, arrays


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


HEADER_FIELDS = ("format", "version", "method", "metadata", "sha256")


def _check_header(path, header: dict) -> None:
    for key in HEADER_FIELDS:
        if key not in header:
            raise InputError(path, f"header field {key}", "missing")
    if header["format"] != FORMAT:
        raise InputError(path, "header field format", f"not a correction model file (format {header['format']!r})")
    version = header["version"]
    if not isinstance(version, int) or isinstance(version, bool) or version < 1:
        raise InputError(path, "header field version", f"bad format version {version!r}")
    if version > VERSION:
        raise InputError(path, "header field version",
                         f"format version {version} is newer than this arreg reads ({VERSION}); upgrade arreg")
    for key in ("metadata", "sha256"):
        if not isinstance(header[key], dict):
            raise InputError(path, f"header field {key}", "must be a JSON object")
    if "bound" in header and (version < 2 or not isinstance(header["bound"], dict)):
        raise InputError(path, "header field bound", "must be a JSON object (format version 2 or later)")


def load_model(path: str | os.PathLike) -> CorrectionModel:
    """Read a model written by :func:`save_model` (any registered method).

    Checked in order, each failure an :class:`InputError` naming the place: the archive
    (``byte N``), the header fields (``header field version`` ...), each array's checksum
    and finiteness (``array NAME``), then the method's own consistency (grid shape ...).
    """
    header, arrays = _read_archive(path)
    _check_header(path, header)
    try:
        cls = method_class(header["method"])
    except ValueError as exc:
        raise InputError(path, "header field method", str(exc)) from None
    digests = header["sha256"]
    missing, unlisted = sorted(set(digests) - set(arrays)), sorted(set(arrays) - set(digests))
    if missing:
        raise InputError(path, f"array {missing[0]}", "missing (the header lists it)")
    if unlisted:
        raise InputError(path, f"array {unlisted[0]}", "not listed in the header")
    for name, array in arrays.items():
        if array_digest(array) != digests[name]:
            raise InputError(path, f"array {name}", "checksum mismatch (file is corrupt)")
        if array.dtype.kind in "fc" and not np.all(np.isfinite(array)):
            raise InputError(path, f"array {name}", "holds NaN or inf")
    bound_arrays = {k: arrays.pop(k) for k in [k for k in arrays if k.startswith(BOUND_PREFIX)]}
    if bound_arrays and "bound" not in header:
        raise InputError(path, f"array {sorted(bound_arrays)[0]}", "an error bound array without header field bound")
    try:
        model = cls.from_arrays(arrays, header["metadata"])
        if "bound" in header:
            model.bound = ErrorBound.from_arrays(bound_arrays, header["bound"])
        return model
    except (ValueError, KeyError, TypeError) as exc:
        # methods name the array first ("array delta_m has shape ..."; "missing array(s) count")
        m = re.match(r"(?:missing )?array(?:\(s\))? (\w+)", str(exc))
        where = f"array {m.group(1)}" if m else f"method {header['method']}"
        reason = str(exc) if not isinstance(exc, KeyError) else f"missing {exc}"
        raise InputError(path, where, _one_line(reason)) from None
