"""Progress display for long jobs. Goes to stderr so stdout can carry JSON/CSV.

On a terminal: a live rich bar. Anywhere else (stderr piped to a log, CI):
plain, complete, flushed lines every few seconds (:mod:`arreg.app.progress_lines`), since
rich then draws nothing live and one final line cut at 80 columns.
"""
from __future__ import annotations

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

from arreg.app.progress_lines import DEFAULT_UNIT, LineProgress

console = Console(stderr=True)


class _BarProgress(Progress):
    """rich's Progress whose tasks always have the ``status`` and ``unit`` fields its columns show."""

    def add_task(self, description, *args, status: str = "", unit: str = DEFAULT_UNIT, **kwargs):
        return super().add_task(description, *args, status=status, unit=unit, **kwargs)


def progress(disable: bool = False) -> Progress | LineProgress:
    """``with progress() as p: task = p.add_task("collect", total=n, status="", unit="samples")``.

    The ``status`` field is a free-text column (kept/rejected counts, last noise metric);
    ``unit`` is the noun of what is counted (default ``items``). Then ``p.update(task,
    advance=1, status=...)`` or ``p.advance(task)``. A live bar when stderr is a terminal
    (as rich decides it: ``FORCE_TERMINAL`` and the like are honoured), else log lines.
    """
    if not console.is_terminal:
        return LineProgress(disable=disable)
    return _BarProgress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                        TextColumn("{task.fields[unit]}"), TextColumn("{task.fields[status]}"),
                        TimeElapsedColumn(), TimeRemainingColumn(), console=console, disable=disable)
