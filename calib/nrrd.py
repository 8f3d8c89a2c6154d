"""Writing a 3D scalar volume as an NRRD file (http://teem.sourceforge.net/nrrd/format.html).

An attached-header ``NRRD0004`` file: a short text header, a blank line, then the voxels
raw, little-endian, the first index fastest (NRRD's order, Fortran order of an ``(nx, ny, nz)``
array). Written by hand because the header is a dozen lines; ``pynrrd`` and 3D Slicer read it
(``tests/calib/test_nrrd.py`` reads it back with pynrrd when that is installed).

``space origin`` is the *centre* of voxel ``(0, 0, 0)`` and ``space directions`` column ``k``
the step of index ``k``, both in the file's ``space`` and in ``space units`` (here always mm):
the world position of voxel ``(i, j, k)`` is ``origin + i d0 + j d1 + k d2``.
"""
from __future__ import annotations

import os

import numpy as np

from arreg.calib.atomic_write import atomic_write

SPACES = ("right-anterior-superior", "left-posterior-superior")
_TYPES = {np.dtype("float32"): "float", np.dtype("float64"): "double", np.dtype("uint8"): "uchar",
          np.dtype("int16"): "short", np.dtype("int32"): "int"}


def _vector(v) -> str:
    return "(" + ",".join(repr(float(x)) for x in v) + ")"


def nrrd_header(shape: tuple[int, int, int], dtype, origin_mm, directions_mm, space: str = SPACES[0],
                fields: dict[str, str] | None = None, comments: list[str] | tuple[str, ...] = ()) -> bytes:
    """The header (ending in its blank line) of a ``shape`` volume of ``dtype``.

    ``directions_mm`` (3, 3): row ``k`` is the world step of index ``k`` (mm); ``fields`` are
    written as NRRD key/value pairs (``key:=value``); ``comments`` as ``#`` lines.
    """
    base = np.dtype(dtype).newbyteorder("=")
    if base not in _TYPES:
        raise ValueError(f"NRRD writer: unsupported voxel type {np.dtype(dtype)}")
    if space not in SPACES:
        raise ValueError(f"NRRD space must be one of {', '.join(SPACES)}")
    d = np.asarray(directions_mm, float).reshape(3, 3)
    origin = np.asarray(origin_mm, float).reshape(3)
    if len(shape) != 3 or min(shape) < 1:
        raise ValueError(f"NRRD writer: a 3D volume needs 3 sizes >= 1, got {shape}")
    if not (np.all(np.isfinite(d)) and np.all(np.isfinite(origin))) or abs(np.linalg.det(d)) == 0:
        raise ValueError("NRRD writer: space directions must be finite and independent, the origin finite")
    lines = ["NRRD0004", *(f"# {c}" for c in comments),
             f"type: {_TYPES[base]}", "dimension: 3", f"space: {space}",
             "sizes: " + " ".join(str(int(n)) for n in shape),
             "space directions: " + " ".join(_vector(row) for row in d),
             "kinds: domain domain domain", "endian: little", "encoding: raw",
             "space origin: " + _vector(origin), 'space units: "mm" "mm" "mm"']
    for key, value in (fields or {}).items():
        if ":=" in key or "\n" in key or "\n" in str(value):
            raise ValueError(f"NRRD key/value {key!r}: no ':=' in keys, no newlines")
        lines.append(f"{key}:={value}")
    return ("\n".join(lines) + "\n\n").encode("ascii")


def write_nrrd(path: str | os.PathLike, volume: np.ndarray, origin_mm, directions_mm, space: str = SPACES[0],
               fields: dict[str, str] | None = None, comments: list[str] | tuple[str, ...] = ()) -> None:
    """Write ``volume`` (nx, ny, nz) to ``path`` atomically; see :func:`nrrd_header`."""
    v = np.asarray(volume)
    if v.ndim != 3:
        raise ValueError(f"NRRD writer: expected a 3D volume, got shape {v.shape}")
    little = v.dtype.newbyteorder("<")
    header = nrrd_header(v.shape, v.dtype, origin_mm, directions_mm, space, fields, comments)
    with atomic_write(path, "wb") as handle:
        handle.write(header)
        handle.write(v.astype(little, copy=False).tobytes(order="F"))
