import shutil
import sqlite3
from collections import namedtuple

import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.app.collection import journal as journal_mod
from arreg.app.collection.export import export_journal
from arreg.app.collection.journal import Journal, SampleRecord
from arreg.calib import rotations as rot
from arreg.calib.errors import InputError
from arreg.calib.readings_csv import read_readings
from .faults import read_only


def _record(rng, k, kept=True):
    def block(n):
        return np.column_stack([np.arange(n) * 0.01 + k, rng.normal(size=(n, 3)), rot.normalize(rng.normal(size=(n, 4)))])
    return SampleRecord(k, block(11), block(3), block(3), kept, (0.001 * k, 0.01, 0.002, 0.003))


def test_samples_roundtrip_and_export(tmp_path, rng):
    path = tmp_path / "s.sqlite"
    records = [_record(rng, k, kept=k != 2) for k in range(5)]
    with Journal.create(path, {"lab": "unc-lab", "seed": 7}, planned_samples=5) as j:
        for r in records:
            j.add_sample(r)
        assert j.counts() == (4, 1)
        with pytest.raises(ValueError, match="sample 3 is already"):
            j.add_sample(records[3])
    with Journal.open(path, writable=False) as j:
        assert j.committed().tolist() == [0, 1, 2, 3, 4]
        assert j.meta()["seed"] == 7 and j.meta()["schema_version"] == journal_mod.SCHEMA_VERSION
        back = j.samples()
    for a, b in zip(records, back):
        assert_allclose(b.tracker, a.tracker)
        assert_allclose(b.truth_raw, a.truth_raw)
        assert b.noise == a.noise and b.kept == a.kept
    assert export_journal(path, tmp_path / "out.csv").samples == 5
    csv = read_readings(tmp_path / "out.csv")
    assert_allclose(csv.of_source("truth").position_m, np.concatenate([r.truth[:, 1:4] for r in records]))
    assert export_journal(path, tmp_path / "kept.csv", kept_only=True).samples == 4


def test_existing_journal_is_not_overwritten(tmp_path, rng):
    path = tmp_path / "s.sqlite"
    Journal.create(path, {}, 1).close()
    with pytest.raises(InputError, match="already exists: pass --resume"):
        Journal.create(path, {}, 1)


def test_full_disk_is_reported_before_any_sample(tmp_path, monkeypatch):
    usage = namedtuple("usage", "total used free")
    monkeypatch.setattr(shutil, "disk_usage", lambda p: usage(10 << 20, 9 << 20, 1 << 20))
    path = tmp_path / "s.sqlite"
    with pytest.raises(InputError, match="not enough free disk space: 1.0 MB free"):
        Journal.create(path, {}, planned_samples=12801)
    assert not path.exists()


def test_disk_filling_mid_session_loses_no_committed_sample(tmp_path, rng):
    path = tmp_path / "s.sqlite"
    with Journal.create(path, {}, 1) as j:
        j._conn.execute("PRAGMA max_page_count = 8")  # SQLite's own "database or disk is full"
        committed = 0
        with pytest.raises(InputError, match=r"sample \d+: cannot commit: database or disk is full"):
            for k in range(1000):
                j.add_sample(_record(rng, k))
                committed += 1
        assert j.committed().tolist() == list(range(committed))
    with Journal.open(path, writable=False) as j:
        assert len(j.samples()) == committed


def test_read_only_journal_is_refused_before_any_sample(tmp_path, rng):
    path = tmp_path / "s.sqlite"
    with Journal.create(path, {}, 1) as j:
        j.add_sample(_record(rng, 0))
    with read_only(path):
        with pytest.raises(InputError, match="readonly|not writable"):
            Journal.open(path, planned_samples=10)
    with Journal.open(path, writable=False) as j:
        assert j.committed().tolist() == [0]


def test_corrupt_and_foreign_files_are_rejected(tmp_path, rng):
    path = tmp_path / "s.sqlite"
    with Journal.create(path, {}, 1) as j:
        j.add_sample(_record(rng, 0))
        j._conn.execute("UPDATE samples SET crc32 = crc32 + 1")
    with pytest.raises(InputError, match="sample 0: corrupt sample"):
        Journal.open(path, writable=False).samples()
    other = tmp_path / "other.sqlite"
    sqlite3.connect(other).execute("CREATE TABLE t (x)").connection.close()
    with pytest.raises(InputError, match="not an arreg journal"):
        Journal.open(other, writable=False)
    (tmp_path / "text.sqlite").write_text("hello, not a database at all" * 100)
    with pytest.raises(InputError, match="not an arreg journal"):
        Journal.open(tmp_path / "text.sqlite", writable=False)
    with pytest.raises(InputError, match="no such journal"):
        Journal.open(tmp_path / "missing.sqlite")
    with Journal.open(path) as j:
        j.set_meta("schema_version", 99)
    with pytest.raises(InputError, match="newer than this arreg"):
        Journal.open(path, writable=False)
