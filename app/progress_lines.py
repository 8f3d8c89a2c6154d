"""Progress as plain log lines, for a stderr that is not a terminal (``make demo > log``, CI).

A live bar needs a terminal; piped, rich draws nothing until the end and then one line cut at
80 columns. :class:`LineProgress` has the part of rich's ``Progress`` interface the jobs use
(``add_task``, ``update``, ``advance``, a context manager) and writes one complete line per
task at most every :data:`LINE_PERIOD_S` seconds, one when it starts and one when it finishes::

    collect: 4000/12801 samples, 67/s, ETA 2:11; kept 3520 rejected 480

(description, done/total and the unit noun, rate since the task started, ETA, the task's
``status`` field). Lines have no width limit and are flushed as written, so a log read while
the job runs is up to date. Lines come from the job's own ``update``/``advance`` calls (no
thread): a job that stops advancing prints nothing new, as it has nothing new to say.
"""
from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass
from typing import Callable, TextIO

LINE_PERIOD_S = 5.0  # at most one line per task this often (plus its first and its last)
DEFAULT_UNIT = "items"  # the noun after done/total when a caller names none


@dataclass
class _Task:
    description: str
    total: float | None
    completed: float
    unit: str
    fields: dict
    t_start_s: float
    completed_at_start: float
    t_line_s: float = -math.inf  # when its last line was written
    last_line: str | None = None
    finished: bool = False  # its last line (the total reached) is written


class LineProgress:
    """``with LineProgress(stream) as p: t = p.add_task("collect", total=n, status="", unit="samples")``.

    stream : where the lines go (None: ``sys.stderr`` at the time of each line).
    clock : seconds, monotonic (tests pass a fake one).
    period_s : the shortest time between two lines of one task.
    """

    def __init__(self, stream: TextIO | None = None, clock: Callable[[], float] = time.monotonic,
                 period_s: float = LINE_PERIOD_S, disable: bool = False):
        self._stream, self._clock, self.period_s, self.disable = stream, clock, period_s, disable
        self._tasks: dict[int, _Task] = {}

    def __enter__(self) -> "LineProgress":
        return self

    def __exit__(self, *exc) -> None:
        """A last line for each task whose state changed since its last line (the job may end
        before its total, e.g. interrupted or a stream with no count)."""
        for task in self._tasks.values():
            if not task.finished:
                self._write(task, self._clock())

    def add_task(self, description: str, total: float | None = 100.0, completed: float = 0,
                 unit: str = DEFAULT_UNIT, visible: bool = True, start: bool = True, **fields) -> int:
        """A new task (rich's signature, plus ``unit``: the noun after done/total); its first line."""
        task_id = len(self._tasks)
        now = self._clock()
        fields.setdefault("status", "")
        task = _Task(description, total, completed, unit, fields, now, completed)
        self._tasks[task_id] = task
        self._write(task, now)
        return task_id

    def update(self, task_id: int, *, total: float | None = None, completed: float | None = None,
               advance: float | None = None, description: str | None = None, unit: str | None = None,
               refresh: bool = False, visible: bool | None = None, **fields) -> None:
        """Rich's ``update``: a line when :attr:`period_s` has passed since the task's last one,
        or when the task reaches its total."""
        task = self._tasks[task_id]
        if total is not None:
            task.total = total
        if completed is not None:
            task.completed = completed
        if advance is not None:
            task.completed += advance
        if description is not None:
            task.description = description
        if unit is not None:
            task.unit = unit
        task.fields.update(fields)
        now = self._clock()
        if task.total is not None and task.completed >= task.total:
            if not task.finished:
                self._write(task, now)
                task.finished = True
        elif now - task.t_line_s >= self.period_s:
            self._write(task, now)

    def advance(self, task_id: int, advance: float = 1) -> None:
        self.update(task_id, advance=advance)

    # --- the line ------------------------------------------------------------------------

    def _write(self, task: _Task, now: float) -> None:
        text = _line(task, now)
        if self.disable or text == task.last_line:
            return  # nothing new since the task's last line
        stream = self._stream if self._stream is not None else sys.stderr
        stream.write(text + "\n")
        stream.flush()
        task.t_line_s, task.last_line = now, text


def _line(task: _Task, now: float) -> str:
    done = _number(task.completed)
    count = f"{done}/{_number(task.total)}" if task.total is not None else done
    parts = [f"{task.description}: {count} {task.unit}"]
    elapsed = now - task.t_start_s
    rate = (task.completed - task.completed_at_start) / elapsed if elapsed > 0 else None
    if rate is not None and rate > 0:
        parts.append(f"{_number(rate, rate=True)}/s")
    if task.total is not None:
        if task.completed >= task.total:
            parts.append(f"done in {_clock_text(elapsed)}")
        elif rate:
            parts.append(f"ETA {_clock_text((task.total - task.completed) / rate)}")
    status = str(task.fields.get("status", "")).strip()
    return ", ".join(parts) + (f"; {status}" if status else "")


def _number(value: float, rate: bool = False) -> str:
    if rate:
        return f"{value:.1f}" if value < 10 else f"{value:.0f}"
    return f"{value:g}" if value != int(value) else str(int(value))


def _clock_text(seconds: float) -> str:
    """``M:SS`` or ``H:MM:SS``."""
    s = int(round(max(seconds, 0.0)))
    h, rest = divmod(s, 3600)
    m, s = divmod(rest, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"
