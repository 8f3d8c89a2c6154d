"""Progress display for long jobs (rich). Goes to stderr so stdout can carry JSON/CSV."""
from __future__ import annotations

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

console = Console(stderr=True)


def progress(disable: bool = False) -> Progress:
    """``with progress() as p: task = p.add_task("collect", total=n, status="")``.

    The ``status`` field is a free-text column (kept/rejected counts, last noise metric).
    """
    return Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                    TextColumn("{task.fields[status]}"), TimeElapsedColumn(), TimeRemainingColumn(),
                    console=console, disable=disable)
