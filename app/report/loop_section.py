"""The report's transformation-loop section: the auxiliary transforms and their errors."""
from __future__ import annotations

from arreg.app.report import html as h
from arreg.app.report.json_table import key_values


def loop_section(loop: dict | None) -> str:
    if loop is None:
        return h.missing("no loop/loop.json (transformation-loop calibration)")
    return (h.note("Auxiliary transforms of the transformation loop (paper §3.5), estimated from the collection's "
                   "poses nearest the transmitter, and their errors against the simulator's truth.")
            + key_values(loop))
