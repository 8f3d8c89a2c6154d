"""``registration_frames.csv``: one row per frame and variant, written by the pipeline and read
by the report through this one schema.

Columns (:data:`COLUMNS`): ``frame``, ``t_s`` (host time, s), ``variant``, ``status`` (``ok`` |
``no_landmarks`` | ``dropout`` | ``outside_table`` | ...), ``n_landmarks_used``,
``n_features_measured``, ``px_mean``, ``px_median``, ``px_max`` (pixels), ``mm_mean`` (on the
board plane), ``pos_err_mm``, ``ori_err_deg`` (pose error against the simulator's truth),
``holloway_pos_px``, ``holloway_ori_px`` (Holloway's split), ``flags``, the frame's fault
kinds joined by ``;`` (empty when clean: :mod:`arreg.app.pipeline.faults`), and the frame's
dynamic-distortion test (:mod:`arreg.app.pipeline.distortion_flag`, the same on every variant's
row; ``nan`` when the frame was not tested): ``distortion_disagreement_mm`` (corrected tracker
vs landmark receiver position), ``distortion_threshold_mm`` (tracker bound + landmark radius)
and ``distortion_true_error_mm`` (the TRUE error of the corrected reading it judged; simulation
only). Floats are written with 4 decimals, a value that could not be measured as ``nan``.
``flags`` and the distortion columns are optional when reading (and writing: an absent one is
written ``nan``), so runs written before them still load; any other missing column, a row of the
wrong length or a field that is not a number is an InputError naming the line.
"""
from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from arreg.calib.atomic_write import atomic_write
from arreg.calib.errors import InputError

REQUIRED = ("frame", "t_s", "variant", "status", "n_landmarks_used", "n_features_measured", "px_mean",
            "px_median", "px_max", "mm_mean", "pos_err_mm", "ori_err_deg", "holloway_pos_px", "holloway_ori_px")
OPTIONAL = ("flags",)
# per-frame numbers of the distortion flag (mm); FrameTable.columns holds them when the file does
OPTIONAL_NUMERIC = ("distortion_disagreement_mm", "distortion_threshold_mm", "distortion_true_error_mm")
COLUMNS = REQUIRED + OPTIONAL + OPTIONAL_NUMERIC
TEXT = ("variant", "status", "flags")
NUMERIC = tuple(c for c in REQUIRED if c not in TEXT)


@dataclass
class FrameTable:
    """Per-frame rows of one variant; numeric columns as float arrays (NaN where empty)."""

    variant: str
    status: np.ndarray  # (F,) str
    columns: dict[str, np.ndarray]  # name -> (F,)
    flags: np.ndarray | None = None  # (F,) str, ';'-joined fault kinds ('' = clean); None in older runs

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]


def _text(value) -> str:
    return f"{value:.4f}" if isinstance(value, float) else str(value)


def write_frames(path: Path, rows: list[dict]) -> None:
    """Rows (dicts with every key of :data:`COLUMNS` but :data:`OPTIONAL_NUMERIC`) to ``path``, atomically."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(COLUMNS)
    for r in rows:
        w.writerow([_text(r.get(c, float("nan")) if c in OPTIONAL_NUMERIC else r[c]) for c in COLUMNS])
    with atomic_write(path) as f:
        f.write(buf.getvalue())


def _number(text: str, path: Path, line: int, column: str) -> float:
    if text.strip() == "":
        return float("nan")
    try:
        return float(text)
    except ValueError:
        raise InputError(path, f"line {line}, column {column}", f"not a number: {text!r}") from None


def read_frames(path: Path) -> dict[str, FrameTable]:
    """The file split by variant, in the file's (the pipeline's display) order."""
    rows: dict[str, list[dict]] = {}
    try:
        with open(path, newline="", encoding="utf-8") as handle:
            reader = csv.DictReader(handle)
            missing = [c for c in REQUIRED if c not in (reader.fieldnames or [])]
            if missing:
                raise InputError(path, "line 1", f"missing column(s): {', '.join(missing)}")
            numeric = NUMERIC + tuple(c for c in OPTIONAL_NUMERIC if c in reader.fieldnames)
            for line, row in enumerate(reader, start=2):
                if None in row or any(v is None for v in row.values()):
                    raise InputError(path, f"line {line}", "wrong number of fields")
                parsed = {c: _number(row[c], path, line, c) for c in numeric}
                parsed["status"] = row["status"]
                parsed["flags"] = row.get("flags")
                rows.setdefault(row["variant"], []).append(parsed)
    except UnicodeDecodeError as exc:
        raise InputError(path, f"byte {exc.start}", "not UTF-8") from None
    has_flags = "flags" in (reader.fieldnames or [])
    return {v: FrameTable(v, np.array([r["status"] for r in rows[v]]),
                          {c: np.array([r[c] for r in rows[v]], float) for c in numeric},
                          np.array([r["flags"] for r in rows[v]], dtype=str) if has_flags else None)
            for v in rows}
