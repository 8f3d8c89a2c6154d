"""Strict JSON output: NaN and inf become null (a missing number, not a fake one), numpy becomes plain."""
from __future__ import annotations

import json
import math
import os

import numpy as np

from arreg.calib.atomic_write import atomic_write


def to_jsonable(value):
    """A copy of ``value`` that ``json.dump(..., allow_nan=False)`` accepts."""
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, np.generic):
        return to_jsonable(value.item())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_json(path: str | os.PathLike, value, indent: int = 2) -> None:
    """Write ``value`` as strict JSON, atomically."""
    with atomic_write(path, "w", encoding="utf-8") as handle:
        json.dump(to_jsonable(value), handle, indent=indent, allow_nan=False)
        handle.write("\n")
