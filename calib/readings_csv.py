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
An optional ``# units: m`` states the position unit; any other unit is rejected (the file
must be converted, not guessed at).

The reader rejects, naming the line (and field) and reason:

* an empty file, a wrong header, a missing or extra column, a last line with no line end
  (the writer ends every line, so a missing one means the copy was cut short — possibly
  mid-number, where the value would otherwise parse);
* a non-numeric value, NaN or inf (readings are never NaN inside arreg: a reading the
  tracker did not deliver is a missing row, not a NaN);
* a coordinate beyond :data:`MAX_PLAUSIBLE_M` (a file in millimetres), a ``units`` hint
  other than metres;
* a quaternion whose norm is off by more than :data:`QUAT_NORM_TOLERANCE` (1e-3; within it
  the quaternion is kept as written, consumers normalise where they rotate);
* an unknown source, and a duplicate sample id: within one source a sample's rows are
  contiguous, so an id that comes back after another sample's rows (two sessions pasted
  together) is ambiguous.

It never renormalises or reorders silently.

Optional trailing columns (:data:`OPTIONAL_COLUMNS`, in that order) carry per-row values a
tool derived, e.g. ``arreg lut apply --uncertainty``'s 95 % error bounds ``pos_err95_m`` and
``ori_err95_rad``; an empty field is NaN (a truth row has no bound). The reader keeps them in
:attr:`Readings.extra`; every reader of the nine columns ignores them.
"""
from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from arreg.calib.atomic_write import atomic_write
from arreg.calib.errors import InputError

HEADER = ("sample", "source", "x", "y", "z", "qw", "qx", "qy", "qz")
SOURCES = ("tracker", "truth")
QUAT_NORM_TOLERANCE = 1e-3
# Neither tracker reaches beyond a few metres; larger coordinates mean the file is not in metres.
MAX_PLAUSIBLE_M = 20.0
METRE_UNITS = ("m", "metre", "metres", "meter", "meters")
OPTIONAL_COLUMNS = ("pos_err95_m", "ori_err95_rad")


@dataclass
class Readings:
    """Rows of the interchange CSV as arrays (N rows)."""

    sample: np.ndarray  # (N,) int64
    source: np.ndarray  # (N,) str, "tracker" | "truth"
    position_m: np.ndarray  # (N, 3), transmitter frame
    quat_wxyz: np.ndarray  # (N, 4), receiver2transmitter
    comments: list[str] = field(default_factory=list)
    extra: dict[str, np.ndarray] = field(default_factory=dict)  # OPTIONAL_COLUMNS present, (N,) float

    def __post_init__(self) -> None:
        self.sample = np.asarray(self.sample, dtype=np.int64).reshape(-1)
        self.source = np.asarray(self.source, dtype="<U7").reshape(-1)
        self.position_m = np.asarray(self.position_m, dtype=float).reshape(-1, 3)
        self.quat_wxyz = np.asarray(self.quat_wxyz, dtype=float).reshape(-1, 4)
        n = len(self.sample)
        if not (len(self.source) == len(self.position_m) == len(self.quat_wxyz) == n):
            raise ValueError("Readings arrays have different lengths")
        self.extra = {k: np.asarray(v, dtype=float).reshape(-1) for k, v in self.extra.items()}
        if any(k not in OPTIONAL_COLUMNS or len(v) != n for k, v in self.extra.items()):
            raise ValueError(f"Readings extra columns must be among {', '.join(OPTIONAL_COLUMNS)}, one value a row")

    def __len__(self) -> int:
        return len(self.sample)

    def subset(self, mask: np.ndarray) -> "Readings":
        return Readings(self.sample[mask], self.source[mask], self.position_m[mask],
                        self.quat_wxyz[mask], list(self.comments), {k: v[mask] for k, v in self.extra.items()})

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
        raw = path.read_bytes()
    except OSError as exc:
        raise InputError(path, None, f"cannot open: {exc.strerror}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(path, f"byte {exc.start}", "not UTF-8 text") from None
    lines = text.splitlines(keepends=True)
    if not lines:
        raise InputError(path, "line 1", "empty file: no header row")
    if not lines[-1].endswith(("\n", "\r")):
        raise InputError(path, f"line {len(lines)}", "no line end: the file looks truncated (cut mid-line; "
                         "if it is complete, end its last line with a newline)")
    samples: list[int] = []
    sources: list[str] = []
    values: list[list[float]] = []
    comments: list[str] = []
    header_seen = False
    extra_names: tuple[str, ...] = ()
    extra_values: list[list[float]] = []
    current: dict[str, int] = {}  # per source: the sample whose rows are being read
    finished: dict[str, set[int]] = {s: set() for s in SOURCES}
    reader = csv.reader(lines)
    for row in reader:
        lineno = reader.line_num
        if not row or (len(row) == 1 and not row[0].strip()):
            continue
        where = f"line {lineno}"
        if row[0].lstrip().startswith("#"):
            comment = ",".join(row).lstrip()[1:].strip()
            _check_units(path, where, comment)
            comments.append(comment)
            continue
        if not header_seen:
            names = tuple(c.strip() for c in row)
            extra_names = names[len(HEADER):]
            if names[:len(HEADER)] != HEADER or extra_names != OPTIONAL_COLUMNS[:len(extra_names)]:
                raise InputError(path, where, f"header must be {','.join(HEADER)} (optionally followed by "
                                 f"{','.join(OPTIONAL_COLUMNS)}), got {','.join(row)}")
            header_seen = True
            continue
        if extra_names and len(row) == len(HEADER) + len(extra_names):
            extra_values.append(_parse_extra(path, where, extra_names, row[len(HEADER):]))
            row = row[:len(HEADER)]
        elif extra_names:
            raise InputError(path, where, f"expected {len(HEADER) + len(extra_names)} fields, got {len(row)}")
        sample, source, nums = _parse_row(path, where, row)
        if current.get(source, sample) != sample:
            finished[source].add(current[source])
        if sample in finished[source]:
            raise InputError(path, f"{where}, field sample",
                             f"duplicate sample id {sample}: its {source} rows already ended above")
        current[source] = sample
        samples.append(sample)
        sources.append(source)
        values.append(nums)
    if not header_seen:
        raise InputError(path, f"line {len(lines)}", "empty file: no header row (only comments or blank lines)")
    arr = np.asarray(values, dtype=float).reshape(-1, 7)
    extra = np.asarray(extra_values, dtype=float).reshape(len(samples), len(extra_names))
    return Readings(np.asarray(samples, dtype=np.int64), np.asarray(sources), arr[:, :3], arr[:, 3:], comments,
                    {name: extra[:, k] for k, name in enumerate(extra_names)})


def _parse_extra(path: Path, where: str, names: tuple[str, ...], texts: list[str]) -> list[float]:
    """The optional columns of one row: a finite number >= 0, or empty (NaN)."""
    out = []
    for name, text in zip(names, texts):
        if not text.strip():
            out.append(math.nan)
            continue
        try:
            v = float(text)
        except ValueError:
            raise InputError(path, f"{where}, field {name}", f"not a number: {text!r}") from None
        if not (math.isfinite(v) and v >= 0):
            raise InputError(path, f"{where}, field {name}", f"must be a finite number >= 0 or empty: {text!r}")
        out.append(v)
    return out


def _check_units(path: Path, where: str, comment: str) -> None:
    fields = comment_fields([comment])
    if "units" in fields and fields["units"].lower() not in METRE_UNITS:
        raise InputError(path, f"{where}, units", f"positions must be in metres, the file says {fields['units']!r}")


def _parse_row(path: Path, where: str, row: list[str]) -> tuple[int, str, list[float]]:
    """Sample id, source and the 7 numbers of one data row, each checked."""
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
        if name in "xyz" and abs(v) > MAX_PLAUSIBLE_M:
            raise InputError(path, f"{where}, field {name}",
                             f"{v:g} is not a plausible position in metres (millimetres?)")
        nums.append(v)
    norm = math.sqrt(sum(c * c for c in nums[3:]))
    if abs(norm - 1.0) > QUAT_NORM_TOLERANCE:
        raise InputError(path, f"{where}, fields qw..qz",
                         f"quaternion norm {norm:.6f} is not 1 (tolerance {QUAT_NORM_TOLERANCE:g})")
    return sample, source, nums


def write_readings(path: str | os.PathLike, readings: Readings, comments: list[str] | None = None) -> None:
    """Write an interchange CSV atomically (full precision, ``repr`` round-trips floats); the
    readings' :attr:`~Readings.extra` columns follow in :data:`OPTIONAL_COLUMNS` order, NaN empty."""
    names = [k for k in OPTIONAL_COLUMNS if k in readings.extra]
    if names != list(OPTIONAL_COLUMNS[:len(names)]):
        raise ValueError(f"extra columns must be a prefix of {', '.join(OPTIONAL_COLUMNS)}, got {', '.join(names)}")
    extra = [readings.extra[k] for k in names]
    with atomic_write(path, "w", encoding="utf-8", newline="") as handle:
        for c in (readings.comments if comments is None else comments):
            handle.write(f"# {c}\n")
        handle.write(",".join(HEADER + tuple(names)) + "\n")
        pos, quat = readings.position_m, readings.quat_wxyz
        for i in range(len(readings)):
            nums = ",".join(repr(float(v)) for v in (*pos[i], *quat[i]))
            tail = "".join("," + (repr(float(col[i])) if math.isfinite(col[i]) else "") for col in extra)
            handle.write(f"{int(readings.sample[i])},{readings.source[i]},{nums}{tail}\n")
