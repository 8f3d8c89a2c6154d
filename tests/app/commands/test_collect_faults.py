"""A full disk and a read-only journal stop ``arreg collect`` before any sample.

The faults are real (see :mod:`.faults`): SQLite's writes fail under ``RLIMIT_FSIZE`` and on
immutable files; "before any sample" is checked by the device never being opened (a spy in
place of ``open_session``), no ``taking`` line in the sample log, and the journal unchanged.
"""
import hashlib

import pytest

from arreg.app.cli import main
from arreg.app.collection import session as session_mod
from arreg.app.collection.journal import Journal

from collection.faults import file_size_limit, read_only  # the journal tests' real write faults


def _argv(journal, samples, *extra):
    return ["collect", "--lab", "unc-lab", "--samples", str(samples), "--journal", str(journal), "--seed", "5",
            "--no-progress", "--log-samples", *extra]


@pytest.fixture
def device_spy(monkeypatch):
    """Counts open_session calls while still opening the real (in-process) devices."""
    calls = []
    real = session_mod.open_session

    def spy(*args, **kwargs):
        calls.append(args)
        return real(*args, **kwargs)

    monkeypatch.setattr(session_mod, "open_session", spy)
    return calls


def _refusal(capsys, campaign, name: str, rc: int, device_spy: list, unchanged: bool, tmp_path) -> str:
    """Record what a refused start did (measured), check it was one clear line; returns the line."""
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    campaign.record(f"collect_refuses_{name}", exit_code=rc, error_lines=len(lines),
                    samples_taken=err.count("taking "), device_opened=len(device_spy), journal_unchanged=unchanged,
                    message=lines[0].replace(str(tmp_path), "TMP") if lines else None)
    assert rc == 2 and len(lines) == 1 and lines[0].startswith("arreg: error: "), err
    assert "taking" not in err and device_spy == [] and unchanged
    return lines[0]


def _digest(path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _journal_of_three(tmp_path, device_spy, capsys):
    """A committed 3-sample journal and its digest, with the spy and captured output reset."""
    journal = tmp_path / "j.sqlite"
    assert main(_argv(journal, 3)) == 0
    device_spy.clear()
    capsys.readouterr()
    return journal, _digest(journal)


@pytest.mark.reliability
def test_full_disk_stops_a_new_session_before_the_device_is_opened(tmp_path, device_spy, capsys, campaign):
    with file_size_limit(0):
        rc = main(_argv(tmp_path / "j.sqlite", 10))
    line = _refusal(capsys, campaign, "full_disk_new", rc, device_spy, list(tmp_path.iterdir()) == [], tmp_path)
    assert str(tmp_path / "j.sqlite") in line and ("disk is full" in line or "disk I/O error" in line), line


@pytest.mark.reliability
def test_full_disk_stops_a_resume_before_the_device_is_opened(tmp_path, device_spy, capsys, campaign):
    journal, before = _journal_of_three(tmp_path, device_spy, capsys)
    with file_size_limit(0):
        rc = main(_argv(journal, 10, "--resume"))
    line = _refusal(capsys, campaign, "full_disk_resume", rc, device_spy, _digest(journal) == before, tmp_path)
    assert str(journal) in line and ("disk is full" in line or "disk I/O error" in line), line
    with Journal.open(journal, writable=False) as j:
        assert j.committed().tolist() == [0, 1, 2] and len(j.samples()) == 3


@pytest.mark.reliability
def test_read_only_journal_stops_a_resume_before_the_device_is_opened(tmp_path, device_spy, capsys, campaign):
    journal, before = _journal_of_three(tmp_path, device_spy, capsys)
    with read_only(journal):
        rc = main(_argv(journal, 10, "--resume"))
    line = _refusal(capsys, campaign, "read_only_journal", rc, device_spy, _digest(journal) == before, tmp_path)
    assert str(journal) in line and ("readonly" in line or "not writable" in line), line


@pytest.mark.reliability
def test_read_only_folder_stops_a_new_session_before_the_device_is_opened(tmp_path, device_spy, capsys, campaign):
    folder = tmp_path / "ro"
    folder.mkdir()
    with read_only(folder):
        rc = main(_argv(folder / "j.sqlite", 10))
    line = _refusal(capsys, campaign, "read_only_folder", rc, device_spy, list(folder.iterdir()) == [], tmp_path)
    assert str(folder / "j.sqlite") in line and "is not writable" in line, line  # outputs.output_file, before the journal


@pytest.mark.reliability
def test_disk_filling_mid_session_keeps_every_committed_sample_and_resumes(tmp_path, capsys, campaign):
    journal, ref = tmp_path / "j.sqlite", tmp_path / "ref.sqlite"
    with file_size_limit(160 << 10):  # room for the schema and about 20 samples, not 80
        rc = main(_argv(journal, 80))
    err = capsys.readouterr().err
    error = [line for line in err.splitlines() if line.startswith("arreg: error: ")]
    reported = [int(line.split()[1]) for line in err.splitlines() if line.startswith("committed ")]
    with Journal.open(journal, writable=False) as j:
        committed, readable = j.committed().tolist(), len(j.samples())
    assert main(_argv(journal, 80, "--resume")) == 0  # space freed: carry on
    assert main(_argv(ref, 80)) == 0
    for path, out in ((journal, "j.csv"), (ref, "r.csv")):
        assert main(["collect", "export", str(path), "-o", str(tmp_path / out)]) == 0
    identical = (tmp_path / "j.csv").read_bytes() == (tmp_path / "r.csv").read_bytes()
    campaign.record("collect_disk_fills_mid_session", exit_code=rc, error_lines=len(error),
                    committed_when_full=len(committed), reported_committed=len(reported),
                    committed_readable=readable, export_identical_after_resume=identical,
                    message=error[0].replace(str(tmp_path), "TMP") if error else None)
    assert rc == 2 and len(error) == 1 and "cannot commit" in error[0] and "sample" in error[0], err
    assert committed == reported == list(range(len(reported))) and readable == len(committed) > 10
    assert identical
