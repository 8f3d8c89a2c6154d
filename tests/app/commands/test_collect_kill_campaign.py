"""SIGKILL ``arreg collect`` at random moments; ``--resume`` loses nothing committed.

Each kill starts ``arreg collect --log-samples`` (resuming after the first), waits until the
run has committed a random 1-3 more samples — the moment is set by progress, not by the
clock, so it lands mid-session however loaded the machine is — then a random extra delay of
up to ~2 sample times (mid-sample, mid-commit or between samples), then SIGKILL. The run's
own log says which samples it started and which it committed, so after each kill we can
measure what was lost: every sample the run reported committed must be in the journal, and
at most the one sample in progress may be missing.

The first run starts cold (``python -m arreg.app.cli``); its time to the first sample is recorded.
The others are forked from a server that has imported arreg once (:mod:`.fork_runner`):
importing numpy, scipy and the simulated lab, not the collection, is most of a run this
short, and a forked child is still its own process, killed as one.
"""
import json
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from arreg.app.cli import main
from arreg.app.collection.journal import Journal
from arreg.calib.errors import InputError

from .fork_runner import ForkRunner

REPO = Path(__file__).parents[3]
ARREG = [sys.executable, "-m", "arreg.app.cli"]
LAB = "unc-lab"


def _argv(journal: Path, samples: int, seed: int) -> list[str]:
    return ["collect", "--lab", LAB, "--samples", str(samples), "--journal", str(journal), "--seed", str(seed),
            "--no-progress"]


def _events(log: Path) -> list[tuple[str, int]]:
    """('taking' | 'committed', k) per complete line of a --log-samples log."""
    out = []
    for line in log.read_text().splitlines():
        word, _, rest = line.partition(" ")
        if word in ("taking", "committed") and rest:
            out.append((word, int(rest.split()[0])))
    return out


def _cold_start(argv: list[str], log: Path) -> subprocess.Popen:
    """``python -m arreg.app.cli ARGV``: arreg as a user starts it, interpreter start-up included."""
    with open(log, "wb") as err:
        return subprocess.Popen(ARREG + argv, stdout=subprocess.DEVNULL, stderr=err, cwd=REPO)


def _kill_run(start, journal: Path, extra_commits: int, delay_s: float, samples: int, seed: int, log: Path,
              timeout_s: float = 120.0) -> tuple[int, list, float]:
    """Run (or resume) a collection with ``start(argv, log)`` and SIGKILL it ``delay_s`` after its
    ``extra_commits``-th commit.

    Returns (return code, the run's log events, seconds from start to its first sample).
    """
    argv = _argv(journal, samples, seed) + ["--log-samples"] + (["--resume"] if journal.exists() else [])
    t0 = time.monotonic()
    proc = start(argv, log)
    startup_s = None
    deadline = t0 + timeout_s
    while time.monotonic() < deadline and proc.poll() is None:
        events = _events(log)
        if startup_s is None and events:
            startup_s = time.monotonic() - t0
        if sum(kind == "committed" for kind, _ in events) >= extra_commits:
            break
        time.sleep(0.002)
    time.sleep(delay_s)
    proc.send_signal(signal.SIGKILL)
    return proc.wait(), _events(log), startup_s if startup_s is not None else float("nan")


def _integrity(journal: Path) -> str:
    conn = sqlite3.connect(f"{journal.resolve().as_uri()}?mode=ro", uri=True)
    try:
        return conn.execute("PRAGMA integrity_check").fetchone()[0]
    finally:
        conn.close()


def _landing(events: list, committed: set[int]) -> str:
    """Where the kill landed, from the run's last log line and the journal."""
    kind, k = events[-1]
    if kind == "committed":
        return "between_samples"
    return "after_commit_before_log" if k in committed else "mid_sample_or_commit"


@pytest.mark.reliability
@pytest.mark.slow
def test_sigkill_at_random_moments_then_resume_equals_an_uninterrupted_run(tmp_path, campaign, capsys):
    kills = campaign.size(test=20, full=100)
    rng = np.random.default_rng(8)
    samples, seed = 8 * kills + 40, 3
    journal = tmp_path / "k.sqlite"
    started = time.monotonic()
    previous: set[int] = set()
    lost, startups, landings = [], [], {}
    corrupt = duplicates = gaps = vanished = unreported = retaken = 0
    with ForkRunner(REPO) as runner:
        for i in range(kills):
            # the first run starts cold, as a user starts arreg; the others fork from a warm server
            start = _cold_start if i == 0 else runner.start
            rc, events, startup_s = _kill_run(start, journal, int(rng.integers(1, 4)), float(rng.uniform(0.0, 0.02)),
                                              samples, seed, tmp_path / f"run{i}.log")
            log_text = (tmp_path / f"run{i}.log").read_text()
            assert rc == -signal.SIGKILL, f"kill {i}: the run ended by itself (rc {rc}): {log_text[-2000:]}"
            with Journal.open(journal, writable=False) as j:
                ids = j.committed().tolist()
                try:
                    j.samples()  # every committed sample reads back, CRC- and size-checked
                except InputError:
                    corrupt += 1
            corrupt += _integrity(journal) != "ok"
            committed = set(ids)
            duplicates += len(ids) - len(committed)
            gaps += ids != list(range(len(ids)))  # something before the last sample was lost
            vanished += len(previous - committed)  # committed by an earlier run, gone now
            reported = {k for kind, k in events if kind == "committed"}
            taken = {k for kind, k in events if kind == "taking"}
            unreported += len(reported - committed)  # the run said committed, the journal has not got it
            retaken += len(taken & previous)  # a resumed run took a committed sample again
            lost.append(len(taken - committed))  # taken by this run and not in the journal
            where = _landing(events, committed)
            landings[where] = landings.get(where, 0) + 1
            startups.append(startup_s)
            previous = committed
    capsys.readouterr()
    assert main(_argv(journal, samples, seed) + ["--resume", "--json"]) == 0
    taken_final = json.loads(capsys.readouterr().out)["taken_this_run"]
    kill_seconds = time.monotonic() - started
    t_ref = time.monotonic()
    assert main(_argv(tmp_path / "ref.sqlite", samples, seed)) == 0
    reference_s = time.monotonic() - t_ref
    for path, out in ((journal, "k.csv"), (tmp_path / "ref.sqlite", "r.csv")):
        assert main(["collect", "export", str(path), "-o", str(tmp_path / out)]) == 0
    identical = (tmp_path / "k.csv").read_bytes() == (tmp_path / "r.csv").read_bytes()
    with Journal.open(journal, writable=False) as j:
        final = j.committed().tolist()
    campaign.record("collect_sigkill", kills=kills, samples=samples, committed_before_final_resume=len(previous),
                    taken_by_final_resume=taken_final, committed_final=len(final), duplicates=duplicates,
                    corrupt=corrupt, gaps=gaps, vanished=vanished, reported_but_missing=unreported, retaken=retaken,
                    lost_per_kill_max=max(lost), lost_total=int(sum(lost)), landings=landings,
                    export_identical=identical, cold_start_to_first_sample_s=round(startups[0], 3),
                    forked_start_to_first_sample_s_median=round(float(np.nanmedian(startups[1:])), 3),
                    kill_phase_s=round(kill_seconds, 1), reference_run_s=round(reference_s, 2),
                    seconds=round(time.monotonic() - started, 1))
    assert (corrupt, duplicates, gaps, vanished, unreported, retaken) == (0, 0, 0, 0, 0, 0)
    assert max(lost) <= 1, f"a kill lost {max(lost)} samples: only the one in progress may be lost"
    assert 0 < len(previous) < samples and taken_final == samples - len(previous)  # each missing sample once
    assert identical, "the resumed session's export differs from an uninterrupted run with the same seed"
    assert final == list(range(samples))
