import os
import signal
import subprocess
import sys
import time
from collections import namedtuple
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from app.cli import main
from app.collection.journal import Journal
from calib.readings_csv import comment_fields, read_readings
from calib.samples import summarize_samples

ARRREG = [sys.executable, "-m", "app.cli"]


def _collect(journal, *extra, samples=24, seed=11):
    return main(["collect", "--lab", "unc-lab", "--samples", str(samples), "--journal", str(journal), "--seed",
                 str(seed), "--no-progress", *extra])


def _export(journal, out):
    assert main(["collect", "export", str(journal), "-o", str(out)]) == 0
    return Path(out).read_text()


def test_collect_export_is_paired_and_close_to_truth(tmp_path, capsys):
    assert _collect(tmp_path / "a.sqlite", "--json") == 0
    assert '"committed": 24' in capsys.readouterr().out
    text = _export(tmp_path / "a.sqlite", tmp_path / "a.csv")
    readings = read_readings(tmp_path / "a.csv")
    s = summarize_samples(readings)
    assert len(s) >= 23  # a sample the simulated person cannot reach is skipped, never faked
    assert (s.n_tracker == 11).all() and (s.n_truth == 3).all()
    err = np.linalg.norm(s.tracker_position_m - s.truth_position_m, axis=1)
    assert 0.0005 < np.median(err) < 0.1  # distorted, but the loop is closed: same receiver, same frame
    with Journal.open(tmp_path / "a.sqlite", writable=False) as j:
        meta = j.meta()
    assert meta["lab"] == "unc-lab" and meta["seed"] == 11 and meta["fob"]["config"]["ert"] is True
    assert meta["calibrations"]["auxiliary_transforms"]["receiver2tip"]["position_m"]
    assert "exported from an arreg collection journal" in text
    # the correction tools read the receiver from here, to warn when a table meets another receiver
    assert comment_fields(readings.comments)["receiver_serial"] == "UNC-RX-0417" == meta["receiver_serial"]


def test_resume_equals_uninterrupted_run(tmp_path):
    assert _collect(tmp_path / "full.sqlite") == 0
    assert _collect(tmp_path / "part.sqlite", samples=10) == 0
    assert _collect(tmp_path / "part.sqlite", "--resume", samples=24) == 0
    assert _export(tmp_path / "full.sqlite", tmp_path / "f.csv") == _export(tmp_path / "part.sqlite", tmp_path / "p.csv")
    with Journal.open(tmp_path / "part.sqlite", writable=False) as j:
        assert j.meta()["resumed"] == 1


def test_resume_keeps_the_sessions_auxiliary_transforms(tmp_path, capsys):
    from calib.importers.auxiliary_json import save_auxiliary
    from calib.auxiliary import AuxiliaryTransforms
    from calib.transforms import Pose
    aux = AuxiliaryTransforms(Pose([0, 0, 0.3], [1, 0, 0, 0], "receiver", "tip"),
                              Pose([0.2, -0.1, 1.0], [0, 1, 0, 0], "base", "transmitter"))
    save_auxiliary(tmp_path / "aux.json", aux)
    assert _collect(tmp_path / "full.sqlite", "--aux", str(tmp_path / "aux.json"), samples=6) == 0
    assert _collect(tmp_path / "part.sqlite", "--aux", str(tmp_path / "aux.json"), samples=3) == 0
    assert _collect(tmp_path / "part.sqlite", "--resume", samples=6) == 0  # no --aux: the session's own
    assert _export(tmp_path / "full.sqlite", tmp_path / "f.csv") == _export(tmp_path / "part.sqlite", tmp_path / "p.csv")
    assert _collect(tmp_path / "other.sqlite", samples=3) == 0
    assert _collect(tmp_path / "other.sqlite", "--resume", "--aux", str(tmp_path / "aux.json"), samples=6) == 2
    assert "other auxiliary transforms" in capsys.readouterr().err


def test_resume_refuses_a_different_session(tmp_path, capsys):
    assert _collect(tmp_path / "a.sqlite", samples=3) == 0
    assert _collect(tmp_path / "a.sqlite", "--resume", seed=12) == 2
    assert "--resume with seed=12 but the session has 11" in capsys.readouterr().err
    assert _collect(tmp_path / "a.sqlite", samples=3) == 2
    assert "already exists: pass --resume" in capsys.readouterr().err


def test_full_disk_fails_before_any_sample(tmp_path, monkeypatch, capsys):
    import shutil
    usage = namedtuple("usage", "total used free")
    monkeypatch.setattr(shutil, "disk_usage", lambda p: usage(1 << 30, (1 << 30) - (3 << 20), 3 << 20))
    assert _collect(tmp_path / "a.sqlite", samples=5000) == 2
    assert "not enough free disk space" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())


def _committed(journal):
    """Committed sample ids, or None while the journal does not exist yet."""
    if not journal.exists():
        return None
    with Journal.open(journal, writable=False) as j:
        return j.committed()


def _kill_run(journal, kill_at, extra_delay, samples, seed, timeout_s=90.0):
    """Start a (resumed) collection, wait until ``kill_at`` samples are committed, then ``extra_delay``
    more (a random moment: mid-sample, mid-commit, between samples), then SIGKILL.

    The moment is set by progress, not by the clock, so it lands mid-session however loaded
    the machine is. Returns (return code, the run's stderr) so a run that ended on its own
    explains itself.
    """
    before = _committed(journal)
    before = 0 if before is None else len(before)
    log = journal.with_suffix(f".{before}.log")
    with open(log, "wb") as err:
        proc = subprocess.Popen(ARRREG + ["collect", "--lab", "unc-lab", "--samples", str(samples), "--journal",
                                          str(journal), "--seed", str(seed), "--no-progress"]
                                + (["--resume"] if journal.exists() else []),
                                stdout=subprocess.DEVNULL, stderr=err, cwd=Path(__file__).parents[3])
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and proc.poll() is None:
        now = _committed(journal)
        if now is not None and len(now) >= kill_at:
            break
        time.sleep(0.005)
    time.sleep(extra_delay)
    proc.send_signal(signal.SIGKILL)
    return proc.wait(), log.read_text()


@pytest.mark.slow
def test_sigkill_at_random_moments_loses_only_the_sample_in_progress(tmp_path):
    rng = np.random.default_rng(4)
    journal, samples, seed = tmp_path / "k.sqlite", 300, 3
    counts = []
    kill_points = np.sort(rng.choice(np.arange(5, samples - 40), size=4, replace=False))
    for kill_at, delay in zip(kill_points, rng.uniform(0.0, 0.03, size=4)):
        rc, stderr = _kill_run(journal, int(kill_at), delay, samples, seed)
        assert rc == -signal.SIGKILL, f"the run ended by itself before the kill (rc {rc}): {stderr[-2000:]}"
        committed = _committed(journal)
        with Journal.open(journal, writable=False) as j:
            j.samples()  # every committed sample reads back, CRC-checked
        assert len(np.unique(committed)) == len(committed)
        assert committed.tolist() == list(range(len(committed)))  # nothing lost in between
        assert len(committed) >= kill_at
        counts.append(len(committed))
    assert counts == sorted(counts) and 0 < counts[-1] < samples
    assert _collect(journal, "--resume", samples=samples, seed=seed) == 0
    assert _collect(tmp_path / "ref.sqlite", samples=samples, seed=seed) == 0
    assert _export(journal, tmp_path / "k.csv") == _export(tmp_path / "ref.sqlite", tmp_path / "r.csv")
