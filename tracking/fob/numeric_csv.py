"""Small all-numeric CSV tables with ``#`` comment lines (trajectories, tracker logs).

:func:`read_numeric_csv` checks what every such table needs: readable UTF-8, the exact
header, the field count, numbers, no NaN/inf. Each error is one :class:`InputError`
naming the file and line; format-specific checks use the returned line numbers.
:func:`unit_quaternions` is the file boundary's one normalisation of the quaternion columns.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from arreg.calib import rotations as rot
from arreg.calib.errors import InputError
from arreg.calib.readings_csv import QUAT_NORM_TOLERANCE


def read_numeric_csv(path: str | Path, header: tuple[str, ...], what: str) -> tuple[np.ndarray, np.ndarray, dict[str, str]]:
    """``(values (N, len(header)), line numbers (N,), metadata from '# key=value' lines)``."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(path, None, f"cannot read {what} ({exc.__class__.__name__}: {exc})") from None
    meta: dict[str, str] = {}
    rows, linenos = [], []
    header_seen = False
    for lineno, line in enumerate(text.splitlines(), 1):
        if line.startswith("#"):
            key, sep, value = line[1:].strip().partition("=")
            if sep:
                meta[key.strip()] = value.strip()
            continue
        if not line.strip():
            continue
        fields = [f.strip() for f in line.split(",")]
        if not header_seen:
            if tuple(fields) != header:
                raise InputError(path, f"line {lineno}", f"header must be {','.join(header)}, got {line.strip()}")
            header_seen = True
            continue
        if len(fields) != len(header):
            raise InputError(path, f"line {lineno}", f"expected {len(header)} fields, got {len(fields)}")
        try:
            values = [float(f) for f in fields]
        except ValueError:
            raise InputError(path, f"line {lineno}", "non-numeric field") from None
        if not np.all(np.isfinite(values)):
            raise InputError(path, f"line {lineno}", "NaN or inf")
        rows.append(values)
        linenos.append(lineno)
    if not header_seen:
        raise InputError(path, None, f"empty {what} (no header line)")
    return np.array(rows, dtype=float).reshape(-1, len(header)), np.array(linenos, dtype=int), meta


def unit_quaternions(path: str | Path, quat_wxyz: np.ndarray, linenos: np.ndarray) -> np.ndarray:
    """``quat_wxyz`` (N, 4) normalised; an :class:`InputError` naming the first line whose norm
    is off by more than :data:`~arreg.calib.readings_csv.QUAT_NORM_TOLERANCE` (a corrupt row,
    not the rounding of written digits)."""
    bad = np.flatnonzero(np.abs(np.linalg.norm(quat_wxyz, axis=1) - 1.0) > QUAT_NORM_TOLERANCE)
    if bad.size:
        raise InputError(path, f"line {linenos[bad[0]]}", "quaternion is not unit length")
    return rot.normalize(quat_wxyz)
