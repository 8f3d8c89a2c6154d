"""The see-through pipeline's outputs as the report reads them (``pipeline/`` of a run).

``registration.json`` holds per-variant summaries and the run's ``faults`` counts;
``registration_frames.csv`` one row per frame and variant (columns below, as
:func:`arreg.app.pipeline.run.run_pipeline` writes them; ``flags``, the frame's fault kinds
(:mod:`arreg.app.pipeline.faults`), is optional so runs written before it still load).
A missing folder is not an error (the report says so); a malformed file is an InputError.
"""
from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from arreg.calib.errors import InputError

FRAME_COLUMNS = ("frame", "t_s", "variant", "status", "n_landmarks_used", "n_features_measured", "px_mean",
                 "px_median", "px_max", "mm_mean", "pos_err_mm", "ori_err_deg", "holloway_pos_px", "holloway_ori_px")
OPTIONAL_COLUMNS = ("flags",)
NUMERIC = tuple(c for c in FRAME_COLUMNS if c not in ("variant", "status"))


@dataclass
class FrameTable:
    """Per-frame rows of one variant; numeric columns as float arrays (NaN where empty)."""

    variant: str
    status: np.ndarray  # (F,) str
    columns: dict[str, np.ndarray]  # name -> (F,)
    flags: np.ndarray | None = None  # (F,) str, ';'-joined fault kinds ('' = clean); None in older runs

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]


def load_json(path: Path) -> dict:
    """A JSON object from ``path``; InputError naming the line on a syntax error."""
    try:
        value = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise InputError(path, f"line {exc.lineno}", f"not valid JSON: {exc.msg}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(path, None, f"cannot read: {exc}") from None
    if not isinstance(value, dict):
        raise InputError(path, None, "expected a JSON object at the top level")
    return value


def load_summary(path: Path) -> dict:
    """``registration.json``; its ``variants`` must map names to objects with ``pixels``."""
    data = load_json(path)
    variants = data.get("variants")
    if not isinstance(variants, dict) or not variants:
        raise InputError(path, "variants", "missing or empty (expected {name: {pixels: {...}, ...}})")
    for name, v in variants.items():
        if not isinstance(v, dict) or not isinstance(v.get("pixels"), dict):
            raise InputError(path, f"variants.{name}", "has no 'pixels' object")
    return data


def _number(text: str, path: Path, line: int, column: str) -> float:
    if text.strip() == "":
        return float("nan")
    try:
        return float(text)
    except ValueError:
        raise InputError(path, f"line {line}, column {column}", f"not a number: {text!r}") from None


def load_frames(path: Path) -> dict[str, FrameTable]:
    """``registration_frames.csv`` split by variant, in the file's (the pipeline's display) order."""
    rows: dict[str, list[dict]] = {}
    try:
        with open(path, newline="", encoding="utf-8") as handle:
            reader = csv.DictReader(handle)
            missing = [c for c in FRAME_COLUMNS if c not in (reader.fieldnames or [])]
            if missing:
                raise InputError(path, "line 1", f"missing column(s): {', '.join(missing)}")
            for line, row in enumerate(reader, start=2):
                if None in row or any(v is None for v in row.values()):
                    raise InputError(path, f"line {line}", "wrong number of fields")
                parsed = {c: _number(row[c], path, line, c) for c in NUMERIC}
                parsed["status"] = row["status"]
                parsed["flags"] = row.get("flags")
                rows.setdefault(row["variant"], []).append(parsed)
    except UnicodeDecodeError as exc:
        raise InputError(path, f"byte {exc.start}", "not UTF-8") from None
    has_flags = "flags" in (reader.fieldnames or [])
    return {v: FrameTable(v, np.array([r["status"] for r in rows[v]]),
                          {c: np.array([r[c] for r in rows[v]], float) for c in NUMERIC},
                          np.array([r["flags"] for r in rows[v]], dtype=str) if has_flags else None)
            for v in rows}


def registration_metrics(summary: dict) -> dict:
    """``registration.<variant>`` entries of metrics.json (pixels, mm, pose, frames as given)."""
    keep = ("pixels", "mm", "pose", "frames", "frames_measured")
    return {name: {k: v[k] for k in keep if k in v} for name, v in summary["variants"].items()}


def pipeline_metrics(summary: dict) -> dict:
    """Throughput, latency and fault counts of the pipeline run."""
    return {k: summary[k] for k in ("fps", "realtime_ratio", "latency_ms", "timing_ms", "faults") if k in summary}
