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


def key_values(result: dict, digits: int = 4) -> str:
    """A two-column table of every scalar leaf of ``result``."""
    return h.table(["quantity", "value"], [[k, v] for k, v in flatten(result)], digits=digits)

