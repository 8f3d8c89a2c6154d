"""The interchange CSV of paired readings, the format every arreg tool reads and writes.

UTF-8, ``#`` lines are comments, header ``sample,source,x,y,z,qw,qx,qy,qz``:

* ``sample``: integer id; a sample has several rows per source (the paper: 11 tracker
  readings, 3 truth readings);
* ``source``: ``tracker`` or ``truth``;
* ``x, y, z``: metres in the transmitter frame (truth rows: where the receiver truly was,
  after the transformation loop has been resolved);
* ``qw, qx, qy, qz``: unit quaternion rotating receiver vectors into the transmitter frame.

Comment lines of the form ``# key: value`` carry metadata (``lab``, ``seed``,
``receiver_serial``, ...); :func:`comment_fields` reads them. Other comments are free text.

The reader rejects, naming the line and reason, a missing or extra column, a
non-numeric value, NaN or inf, a quaternion whose norm is off by more than 1e-3, and an
unknown source. It never renormalises or reorders silently.
"""
from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from calib.atomic_write import atomic_write
from calib.errors import InputError

HEADER = ("sample", "source", "x", "y", "z", "qw", "qx", "qy", "qz")
SOURCES = ("tracker", "truth")
QUAT_NORM_TOLERANCE = 1e-3


@dataclass
class Readings:
    """Rows of the interchange CSV as arrays (N rows)."""

    sample: np.ndarray  # (N,) int64
    source: np.ndarray  # (N,) str, "tracker" | "truth"
    position_m: np.ndarray  # (N, 3), transmitter frame
    quat_wxyz: np.ndarray  # (N, 4), receiver2transmitter
    comments: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.sample = np.asarray(self.sample, dtype=np.int64).reshape(-1)
        self.source = np.asarray(self.source, dtype="<U7").reshape(-1)
        self.position_m = np.asarray(self.position_m, dtype=float).reshape(-1, 3)
        self.quat_wxyz = np.asarray(self.quat_wxyz, dtype=float).reshape(-1, 4)
        n = len(self.sample)
        if not (len(self.source) == len(self.position_m) == len(self.quat_wxyz) == n):
            raise ValueError("Readings arrays have different lengths")

    def __len__(self) -> int:
        return len(self.sample)

    def subset(self, mask: np.ndarray) -> "Readings":
        return Readings(self.sample[mask], self.source[mask], self.position_m[mask],
                        self.quat_wxyz[mask], list(self.comments))

    def of_source(self, source: str) -> "Readings":
        return self.subset(self.source == source)

    @staticmethod
    def concatenate(parts: list["Readings"]) -> "Readings":
        return Readings(np.concatenate([p.sample for p in parts]), np.concatenate([p.source for p in parts]),
                        np.concatenate([p.position_m for p in parts]),
                        np.concatenate([p.quat_wxyz for p in parts]),
                        [c for p in parts for c in p.comments])


def comment_fields(comments: list[str]) -> dict[str, str]:
    """``key: value`` comment lines as a dict (first occurrence wins; free text is skipped)."""
    out: dict[str, str] = {}
    for line in comments:
        key, sep, value = line.partition(":")
        key = key.strip()
        if sep and key and " " not in key and key not in out:
            out[key] = value.strip()
    return out


def read_readings(path: str | os.PathLike) -> Readings:
    """Parse and validate an interchange CSV; raises :class:`InputError` naming the line."""
    path = Path(path)
    try:
        handle = path.open("r", encoding="utf-8", newline="")
    except OSError as exc:
        raise InputError(path, None, f"cannot open: {exc.strerror}") from None
    samples: list[int] = []
    sources: list[str] = []
    values: list[list[float]] = []
    comments: list[str] = []
    header_seen = False
    with handle:
        try:
            lines = list(handle)
        except UnicodeDecodeError as exc:
            raise InputError(path, f"byte {exc.start}", "not UTF-8 text") from None
    reader = csv.reader(lines)
    for row in reader:
        lineno = reader.line_num
        if not row or (len(row) == 1 and not row[0].strip()):
            continue
        if row[0].lstrip().startswith("#"):
            comments.append(",".join(row).lstrip()[1:].strip())
            continue
        where = f"line {lineno}"
        if not header_seen:
            if tuple(c.strip() for c in row) != HEADER:
                raise InputError(path, where, f"header must be {','.join(HEADER)}, got {','.join(row)}")
            header_seen = True
            continue
        if len(row) != len(HEADER):
            kind = "missing" if len(row) < len(HEADER) else "extra"
            raise InputError(path, where, f"{kind} column: expected {len(HEADER)} fields, got {len(row)}")
        try:
            sample = int(row[0])
        except ValueError:
            raise InputError(path, f"{where}, field sample", f"not an integer: {row[0]!r}") from None
        source = row[1].strip()
        if source not in SOURCES:
            raise InputError(path, f"{where}, field source", f"unknown source {source!r} (expected tracker or truth)")
        nums = []
        for name, text in zip(HEADER[2:], row[2:]):
            try:
                v = float(text)
            except ValueError:
                raise InputError(path, f"{where}, field {name}", f"not a number: {text!r}") from None
            if not math.isfinite(v):
                raise InputError(path, f"{where}, field {name}", f"not finite: {text!r}")
            nums.append(v)
        norm = math.sqrt(sum(c * c for c in nums[3:]))
        if abs(norm - 1.0) > QUAT_NORM_TOLERANCE:
            raise InputError(path, f"{where}, fields qw..qz", f"quaternion norm {norm:.6f} is not 1 (tolerance 1e-3)")
        samples.append(sample)
        sources.append(source)
        values.append(nums)
    if not header_seen:
        raise InputError(path, None, "empty file: no header row")
    arr = np.asarray(values, dtype=float).reshape(-1, 7)
    return Readings(np.asarray(samples, dtype=np.int64), np.asarray(sources), arr[:, :3], arr[:, 3:], comments)


def write_readings(path: str | os.PathLike, readings: Readings, comments: list[str] | None = None) -> None:
    """Write an interchange CSV atomically (full precision, ``repr`` round-trips floats)."""
    with atomic_write(path, "w", encoding="utf-8", newline="") as handle:
        for c in (readings.comments if comments is None else comments):
            handle.write(f"# {c}\n")
        handle.write(",".join(HEADER) + "\n")
        pos, quat = readings.position_m, readings.quat_wxyz
        for i in range(len(readings)):
            nums = ",".join(repr(float(v)) for v in (*pos[i], *quat[i]))
            handle.write(f"{int(readings.sample[i])},{readings.source[i]},{nums}\n")
