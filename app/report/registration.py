"""The see-through pipeline's outputs as the report reads them (``pipeline/`` of a run).

``registration.json`` holds per-variant summaries and the run's ``faults`` counts;
``registration_frames.csv`` one row per frame and variant, read through the schema the
pipeline writes it with (:mod:`arreg.app.pipeline.frames_csv`).
A missing folder is not an error (the report says so); a malformed file is an InputError.
"""
from __future__ import annotations

import json
from pathlib import Path

from arreg.calib.errors import InputError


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


def registration_metrics(summary: dict) -> dict:
    """``registration.<variant>`` entries of metrics.json (pixels, mm, pose, frames as given)."""
    keep = ("pixels", "mm", "pose", "frames", "frames_measured")
    return {name: {k: v[k] for k in keep if k in v} for name, v in summary["variants"].items()}


def pipeline_metrics(summary: dict) -> dict:
    """Throughput, latency and fault counts of the pipeline run."""
    return {k: summary[k] for k in ("fps", "realtime_ratio", "latency_ms", "timing_ms", "faults") if k in summary}
