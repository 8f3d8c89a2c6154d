"""A JSON result shown as a table of dotted keys and values (the loop's, the camera's, ...).

Steps write their own JSON; the report shows any of them without knowing its layout.
"""
from __future__ import annotations

from arreg.app.report import html as h

SHORT_LIST = 6  # lists up to this long are shown inline; longer ones (matrices of stations) are elided


def short_list(values) -> str | None:
    return "[" + ", ".join(f"{v:.4g}" for v in values) + "]" if isinstance(values, list) else None


def flatten(value, prefix: str = "") -> list[tuple[str, object]]:
    """Scalar leaves of a JSON value as ``(dotted.key, value)``; short lists as text."""
    if isinstance(value, dict):
        return [kv for k, v in value.items() for kv in flatten(v, f"{prefix}.{k}" if prefix else str(k))]
    if isinstance(value, list):
        if len(value) <= SHORT_LIST and all(isinstance(v, (int, float)) for v in value):
            return [(prefix, short_list(value))]
        if all(isinstance(v, (int, float, list)) for v in value):
            return [(prefix, f"({len(value)} values)")]
        return [kv for i, v in enumerate(value) for kv in flatten(v, f"{prefix}[{i}]")]
    return [(prefix, value)]


UNITS = {"mm": "mm", "m": "m", "deg": "deg", "px": "px", "s": "s", "ms": "ms", "pct": "%", "percent": "%",
         "hz": "Hz", "m2": "m²", "litres": "l"}


def human_key(dotted: str) -> str:
    """``"errors_vs_truth.receiver2tip.position_mm"`` -> ``"errors vs truth › receiver2tip › position (mm)"``:
    a JSON path as a column or row name, the unit suffix as a unit."""
    words = []
    for part in dotted.split("."):
        stem, _, suffix = part.rpartition("_")
        unit = UNITS.get(suffix) if stem else None
        words.append((stem.replace("_", " ") + f" ({unit})") if unit else part.replace("_", " "))
    return " › ".join(words)


SIGNIFICANT = 4  # a step's JSON holds figures of every size (m, mm, counts): four significant digits each


def significant(value, digits: int = SIGNIFICANT):
    """A float as text with ``digits`` significant digits (no exponent for everyday sizes); others as they are."""
    if isinstance(value, float) and not isinstance(value, bool) and value == value and abs(value) < 1e15:
        return f"{value:.{digits}g}" if value == 0 or 1e-4 <= abs(value) < 10 ** digits else h.rounded(value, 0)
    return value


def key_values(result: dict) -> str:
    """A two-column table of every scalar leaf of ``result``, named in words."""
    return h.table(["quantity", "value"], [[human_key(k), significant(v)] for k, v in flatten(result)])

