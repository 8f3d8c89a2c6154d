"""The report's targets table: each target by what it measures, our value, what is wanted, the verdict.

The metrics.json key of each target is in its row's tooltip (``title``), not in a column: the
reader wants the quantity, a script reads ``metrics.json``.
"""
from __future__ import annotations

from arreg.app.report import html as h
from arreg.app.report.targets import MEASURES


def wanted_text(target: str) -> str:
    """``">= 75 (paper 78.6)"`` as ``"≥ 75 (paper 78.6)"``: the stored text with typeset relations."""
    return target.replace(">=", "≥").replace("<=", "≤")


def _ours(t: dict) -> str:
    value = h.fmt(t["value"])
    load = t.get("load")
    return value if load is None else f"{value} (1-minute load {load:.2f})"


def targets_section(targets: dict) -> str:
    if not targets:
        return h.missing("no targets could be checked (no calibration or pipeline results)")
    rows = "".join(
        f'<tr><td class="text" title="metrics.json: targets.{h.esc(k)}">{h.esc(MEASURES.get(k, k))}</td>'
        f"<td>{h.esc(_ours(t))}</td><td>{h.esc(wanted_text(t['target']))}</td>"
        f"<td>{h.verdict(t['met'], t.get('verdict'))}</td></tr>" for k, t in targets.items())
    return (h.note("Each target, what it measures, this run's value and the goal (the paper's figure where there is "
                   "one). A speed measured on a busy machine that falls short is not judged: the shortfall would be "
                   "the machine's. Hover a row for its key in metrics.json.")
            + '<div class="table-wrap"><table><thead><tr><th>what is measured</th><th>ours</th><th>wanted</th>'
              f"<th>verdict</th></tr></thead><tbody>{rows}</tbody></table></div>")
