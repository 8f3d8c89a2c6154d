"""Progress display for long jobs. Goes to stderr so stdout can carry JSON/CSV.

On a terminal: a live rich bar. Anywhere else (stderr piped to a log, CI):
plain, complete, flushed lines every few seconds (:mod:`arreg.app.progress_lines`), since
rich then draws nothing live and one final line cut at 80 columns. A terminal is a stderr
that is a TTY *and* that rich would draw on (``TTY_COMPATIBLE=0`` says no); ``FORCE_COLOR``,
which CI services set for colour in their logs, does not make a log a terminal here.
"""
from __future__ import annotations

import sys

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

from arreg.app.progress_lines import DEFAULT_UNIT, LineProgress

console = Console(stderr=True)


class _BarProgress(Progress):
    """rich's Progress whose tasks always have the ``status`` and ``unit`` fields its columns show."""

    def add_task(self, description, *args, status: str = "", unit: str = DEFAULT_UNIT, **kwargs):
        return super().add_task(description, *args, status=status, unit=unit, **kwargs)


def stderr_is_terminal() -> bool:
    """Whether a live bar can be drawn on stderr."""
    isatty = getattr(sys.stderr, "isatty", None)
    try:
        return bool(isatty and isatty()) and console.is_terminal
    except ValueError:  # closed (the end of a test session)
        return False


def progress(disable: bool = False) -> Progress | LineProgress:
    """``with progress() as p: task = p.add_task("collect", total=n, status="", unit="samples")``.

    The ``status`` field is a free-text column (kept/rejected counts, last noise metric);
    ``unit`` is the noun of what is counted (default ``items``). Then ``p.update(task,
    advance=1, status=...)`` or ``p.advance(task)``. A live bar when stderr is a terminal
    (see the module doc), else log lines.
    """
    if not stderr_is_terminal():
        return LineProgress(disable=disable)
    return _BarProgress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                        TextColumn("{task.fields[unit]}"), TextColumn("{task.fields[status]}"),
                        TimeElapsedColumn(), TimeRemainingColumn(), console=console, disable=disable)
