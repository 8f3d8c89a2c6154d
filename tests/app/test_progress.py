"""Progress on a stderr that is not a terminal: complete, flushed lines every few seconds (issue 16 part 4)."""
import io

from arreg.app import progress as progress_module
from arreg.app.progress import progress
from arreg.app.progress_lines import LINE_PERIOD_S, LineProgress


class FakeClock:
    def __init__(self):
        self.t_s = 100.0

    def __call__(self):
        return self.t_s


class Flushes(io.StringIO):
    """Counts flushes, and what was written when each came."""

    def __init__(self):
        super().__init__()
        self.flushed: list[str] = []

    def flush(self):
        self.flushed.append(self.getvalue())


def _collect(stream, clock, total=12801, per_s=67, seconds=20.0, step_s=1.0, **task):
    with LineProgress(stream, clock) as p:
        t = p.add_task("collect", total=total, status="", unit="samples", **task)
        while clock.t_s < 100.0 + seconds - 1e-9:
            clock.t_s += step_s
            p.update(t, advance=per_s * step_s, status="kept 3520 rejected 480 · last noise 2.4 mm / 0.002 deg")
    return stream.getvalue().splitlines()


def test_lines_every_period_with_count_unit_rate_eta_and_status():
    clock, out = FakeClock(), Flushes()
    lines = _collect(out, clock)
    # the first line when the task starts, then one per LINE_PERIOD_S (the exit has nothing new)
    assert len(lines) == 1 + int(20.0 / LINE_PERIOD_S)
    assert lines[0] == "collect: 0/12801 samples"
    assert lines[1] == ("collect: 335/12801 samples, 67/s, ETA 3:06; kept 3520 rejected 480 · "
                        "last noise 2.4 mm / 0.002 deg")
    assert all(len(line) > 80 for line in lines[1:])  # never cut at a terminal width
    assert lines[-1].startswith("collect: 1340/12801 samples, 67/s, ETA 2:51")
    assert out.flushed[0] == lines[0] + "\n"  # flushed as written: a log read meanwhile is up to date
    assert len(out.flushed) == len(lines)


def test_a_line_when_the_task_finishes_and_none_after():
    clock, out = FakeClock(), io.StringIO()
    lines = _collect(out, clock, total=134, seconds=3.0)
    assert lines == ["collect: 0/134 samples",
                     "collect: 134/134 samples, 67/s, done in 0:02; kept 3520 rejected 480 · "
                     "last noise 2.4 mm / 0.002 deg"]


def test_resumed_task_rate_counts_this_run_only_and_unknown_total():
    clock, out = FakeClock(), io.StringIO()
    with LineProgress(out, clock) as p:
        t = p.add_task("collect", total=1500, completed=1000, unit="samples")
        clock.t_s += 10
        p.advance(t, 200)
        u = p.add_task("error bound", total=None, status="cross-validation fits")
        clock.t_s += 10
        p.update(u, completed=3)
        p.update(u, completed=5, total=5)
    lines = out.getvalue().splitlines()
    assert lines[1] == "collect: 1200/1500 samples, 20/s, ETA 0:15"
    assert lines[2] == "error bound: 0 items; cross-validation fits"
    assert lines[3] == "error bound: 3 items, 0.3/s; cross-validation fits"
    assert lines[4] == "error bound: 5/5 items, 0.5/s, done in 0:10; cross-validation fits"
    assert lines[5] == "collect: 1200/1500 samples, 10/s, ETA 0:30"  # the exit: unfinished, state moved


def test_disabled_writes_nothing():
    clock, out = FakeClock(), io.StringIO()
    with LineProgress(out, clock, disable=True) as p:
        t = p.add_task("collect", total=3, status="")
        p.advance(t, 3)
    assert out.getvalue() == ""


def test_progress_gives_lines_when_stderr_is_not_a_terminal(capsys, monkeypatch):
    # FORCE_COLOR, which CI sets for coloured logs, makes rich take any stream for a terminal
    monkeypatch.setattr(progress_module.console, "_environ", {"FORCE_COLOR": "1"})
    assert progress_module.console.is_terminal and not progress_module.stderr_is_terminal()
    with progress() as p:  # the callers' interface, unchanged
        t = p.add_task("report", total=2, status="loading")
        p.update(t, advance=1, status="figures")
        p.advance(t)
    err = capsys.readouterr().err.splitlines()
    assert err[0] == "report: 0/2 items; loading"
    assert err[-1].startswith("report: 2/2 items") and err[-1].endswith("; figures")
    with progress(disable=True) as p:
        p.advance(p.add_task("quiet", total=1, status=""))
    assert capsys.readouterr().err == ""


class Tty(io.StringIO):
    def isatty(self):
        return True


def test_progress_is_rich_on_a_terminal(monkeypatch):
    monkeypatch.setattr(progress_module.sys, "stderr", Tty())
    monkeypatch.setattr(progress_module.console, "_force_terminal", True)
    with progress(disable=True) as p:
        t = p.add_task("collect", total=2)  # status and unit get defaults the columns need
        p.update(t, advance=2, status="done")
    assert not isinstance(p, LineProgress)
