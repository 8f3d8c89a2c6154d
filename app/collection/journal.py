"""The collection journal: one SQLite file (WAL) per session, one transaction per sample.

A calibration session is hours of someone's work, so each sample is committed the moment
it is taken: killing the process loses at most the sample in progress, and ``--resume``
carries on from the first sample not yet in the journal. The session's configuration
(lab, devices, seed, plan, auxiliary transforms) is stored once in ``meta``; every sample
row holds its readings as little-endian float64 blobs with a CRC32, checked on read.

Tables
------
``meta(key TEXT PRIMARY KEY, value TEXT)`` — JSON values.
``samples(k INTEGER PRIMARY KEY, kept, tracker_noise_pos_m, tracker_noise_ori,
truth_noise_pos_m, truth_noise_ori, n_tracker, n_truth, tracker BLOB, truth BLOB,
truth_raw BLOB, crc32, committed_at)`` where ``tracker`` is (n_tracker, 8)
``t_host_s, x, y, z, qw, qx, qy, qz`` (receiver2transmitter), ``truth`` the truth readings
closed into the transmitter frame, ``truth_raw`` the truth device's own poses (e.g.
``tip2base``) so a session can be re-closed with better auxiliary transforms.
"""
from __future__ import annotations

import contextlib
import json
import os
import shutil
import sqlite3
import time
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from arreg.calib.errors import InputError
from arreg.calib.readings_csv import Readings

SCHEMA_VERSION = 1
APPLICATION_ID = 0x61727267  # "arrg": marks the file as an arreg journal
# A sample with 11 + 3 readings is about 1.5 kB in SQLite; ask for that per planned
# sample plus a margin before starting, so a full disk is reported up front.
BYTES_PER_SAMPLE = 2048
MIN_FREE_BYTES = 4 << 20

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS samples (
    k INTEGER PRIMARY KEY, kept INTEGER NOT NULL,
    tracker_noise_pos_m REAL, tracker_noise_ori REAL, truth_noise_pos_m REAL, truth_noise_ori REAL,
    n_tracker INTEGER NOT NULL, n_truth INTEGER NOT NULL,
    tracker BLOB NOT NULL, truth BLOB NOT NULL, truth_raw BLOB NOT NULL,
    crc32 INTEGER NOT NULL, committed_at REAL NOT NULL);
"""


@dataclass(frozen=True)
class SampleRecord:
    """One sample as journalled (arrays are float64).

    tracker : (N, 8) ``t_host_s, x, y, z, qw, qx, qy, qz`` receiver2transmitter, metres.
    truth : (M, 8) the same layout, truth closed into the transmitter frame.
    truth_raw : (M, 8) the truth device's own readings (e.g. tip2base), same layout.
    noise : (tracker pos m, tracker ori, truth pos m, truth ori) — paper §3.2 metrics.
    """

    k: int
    tracker: np.ndarray
    truth: np.ndarray
    truth_raw: np.ndarray
    kept: bool
    noise: tuple[float, float, float, float]


def _blob(a: np.ndarray) -> bytes:
    return np.ascontiguousarray(a, dtype="<f8").tobytes()


def _crc(*blobs: bytes) -> int:
    crc = 0
    for b in blobs:
        crc = zlib.crc32(b, crc)
    return crc


class Journal:
    """An open collection journal. Use :meth:`create` or :meth:`open`; close with ``with``."""

    def __init__(self, path: Path, conn: sqlite3.Connection):
        self.path = path
        self._conn = conn

    # --- opening -----------------------------------------------------------------------

    @staticmethod
    def check_new(path: str | os.PathLike, planned_samples: int) -> None:
        """Raise :class:`InputError` now if a new journal could not be created at ``path``.

        Besides the free-space estimate this really writes: a WAL-mode SQLite file beside
        ``path`` (removed again), so a read-only folder, a quota or a file-size limit is
        reported before any device is opened, not after the first sample.
        """
        path = Path(path)
        if path.exists():
            raise InputError(path, None, "journal already exists: pass --resume to continue it, "
                                         "or choose a new file")
        _check_free_space(path, planned_samples)
        probe = path.with_name(f".{path.name}.probe")
        _remove_sqlite_files(probe)
        try:
            journal = Journal(path, _connect(probe, create=True, shown=path))
            try:
                journal._probe_write()
            finally:
                journal.close()
        finally:
            _remove_sqlite_files(probe)

    @classmethod
    def create(cls, path: str | os.PathLike, meta: dict, planned_samples: int) -> "Journal":
        """Start a new session; refuses an existing file (use :meth:`open` to resume).

        The schema and meta are written to a temporary sibling that is renamed into place, so a
        crash during creation leaves no half-made journal that ``--resume`` would trip over.
        """
        path = Path(path)
        cls.check_new(path, planned_samples)
        tmp = path.with_name(f".{path.name}.creating")
        _remove_sqlite_files(tmp)
        journal = cls(tmp, _connect(tmp, create=True, shown=path))
        try:
            journal._probe_write()
            with journal._transaction():
                journal._conn.execute(f"PRAGMA application_id = {APPLICATION_ID}")
                for stmt in filter(str.strip, _SCHEMA.split(";")):
                    journal._conn.execute(stmt)
                doc = {"schema_version": SCHEMA_VERSION, "created_unix_s": time.time(), **meta}
                journal._conn.executemany("INSERT INTO meta VALUES (?, ?)",
                                          [(k, json.dumps(v)) for k, v in doc.items()])
            journal.close()  # checkpoints the WAL into the file before it is renamed
            os.replace(tmp, path)
            _fsync_folder(path.parent)
        except BaseException:
            journal.close()
            _remove_sqlite_files(tmp)
            raise
        return cls.open(path, planned_samples)

    @classmethod
    def open(cls, path: str | os.PathLike, planned_samples: int = 0, writable: bool = True) -> "Journal":
        """Open an existing journal (to resume when ``writable``, else to read/export)."""
        path = Path(path)
        if not path.is_file():
            raise InputError(path, None, "no such journal")
        if writable:
            _check_free_space(path, planned_samples)
        journal = cls(path, _connect(path, create=False, writable=writable))
        try:
            journal._validate()
            if writable:
                journal._probe_write()
        except BaseException:
            journal.close()
            raise
        return journal

    def _validate(self) -> None:
        try:
            app_id = self._conn.execute("PRAGMA application_id").fetchone()[0]
            tables = {r[0] for r in self._conn.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        except sqlite3.OperationalError as exc:  # a valid file that cannot be read here (I/O, locks)
            raise InputError(self.path, None, f"cannot read journal: {_reason(exc)}") from None
        except sqlite3.DatabaseError as exc:
            raise InputError(self.path, None, f"not an arreg journal ({exc})") from None
        if app_id != APPLICATION_ID or not {"meta", "samples"} <= tables:
            raise InputError(self.path, None, "not an arreg journal (no arreg application id / tables)")
        version = self.meta().get("schema_version")
        if not isinstance(version, int) or version > SCHEMA_VERSION:
            raise InputError(self.path, "meta schema_version",
                             f"journal version {version!r} is newer than this arreg ({SCHEMA_VERSION})")

    def _probe_write(self) -> None:
        """A real write transaction now, so read-only files or full disks fail before any sample."""
        try:
            with self._transaction():
                self._conn.execute("CREATE TABLE IF NOT EXISTS _probe (x)")
                self._conn.execute("DROP TABLE _probe")
        except sqlite3.OperationalError as exc:
            raise InputError(self.path, None, f"journal is not writable: {_reason(exc)}") from None

    @contextlib.contextmanager
    def _transaction(self):
        self._conn.execute("BEGIN IMMEDIATE")
        try:
            yield
            self._conn.execute("COMMIT")
        except BaseException:
            # SQLite may already have rolled back (e.g. disk full); do not mask the cause.
            if self._conn.in_transaction:
                self._conn.execute("ROLLBACK")
            raise

    # --- writing -----------------------------------------------------------------------

    def add_sample(self, record: SampleRecord) -> None:
        """Commit one sample (one transaction); raises :class:`InputError` on a full disk."""
        blobs = (_blob(record.tracker), _blob(record.truth), _blob(record.truth_raw))
        try:
            with self._transaction():
                self._conn.execute(
                    "INSERT INTO samples VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                    (int(record.k), int(record.kept), *map(float, record.noise), len(record.tracker),
                     len(record.truth), *blobs, _crc(*blobs), time.time()))
        except sqlite3.IntegrityError:
            raise ValueError(f"sample {record.k} is already in the journal") from None
        except sqlite3.OperationalError as exc:
            raise InputError(self.path, f"sample {record.k}", f"cannot commit: {_reason(exc)}") from None

    def set_meta(self, key: str, value) -> None:
        with self._transaction():
            self._conn.execute("INSERT OR REPLACE INTO meta VALUES (?, ?)", (key, json.dumps(value)))

    # --- reading -----------------------------------------------------------------------

    def meta(self) -> dict:
        return {k: json.loads(v) for k, v in self._conn.execute("SELECT key, value FROM meta")}

    def committed(self) -> np.ndarray:
        """Sample indices already committed, ascending."""
        return np.array([r[0] for r in self._conn.execute("SELECT k FROM samples ORDER BY k")], dtype=np.int64)

    def counts(self) -> tuple[int, int]:
        """(kept, rejected) samples committed so far."""
        row = self._conn.execute("SELECT COALESCE(SUM(kept), 0), COUNT(*) FROM samples").fetchone()
        return int(row[0]), int(row[1] - row[0])

    def samples(self) -> list[SampleRecord]:
        """Every committed sample in order, CRC-checked."""
        out = []
        query = ("SELECT k, kept, tracker_noise_pos_m, tracker_noise_ori, truth_noise_pos_m, truth_noise_ori, "
                 "n_tracker, n_truth, tracker, truth, truth_raw, crc32 FROM samples ORDER BY k")
        for k, kept, a, b, c, d, n_t, n_g, t_blob, g_blob, r_blob, crc in self._conn.execute(query):
            if _crc(t_blob, g_blob, r_blob) != crc or len(t_blob) != n_t * 64 or len(g_blob) != n_g * 64:
                raise InputError(self.path, f"sample {k}", "corrupt sample (CRC or size mismatch)")
            arrays = [np.frombuffer(b_, dtype="<f8").reshape(-1, 8) for b_ in (t_blob, g_blob, r_blob)]
            out.append(SampleRecord(k, *arrays, bool(kept), (a, b, c, d)))
        return out

    def readings(self, kept_only: bool = False) -> Readings:
        """All committed readings as interchange readings (truth in the transmitter frame)."""
        records = [r for r in self.samples() if r.kept or not kept_only]
        ids, sources, rows = [], [], []
        for r in records:
            ids += [r.k] * (len(r.tracker) + len(r.truth))
            sources += ["tracker"] * len(r.tracker) + ["truth"] * len(r.truth)
            rows += [r.tracker, r.truth]
        values = np.concatenate(rows) if rows else np.zeros((0, 8))
        meta = self.meta()
        comments = [f"exported from an arreg collection journal: {len(records)} samples"
                    + (" (kept only)" if kept_only else ""),
                    *(f"{k}: {meta[k]}" for k in ("lab", "seed", "port", "receiver_serial") if k in meta)]
        return Readings(np.asarray(ids, dtype=np.int64), np.asarray(sources, dtype="<U7"),
                        values[:, 1:4], values[:, 4:8], comments)

    def close(self) -> None:
        self._conn.close()

    def __enter__(self) -> "Journal":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _reason(exc: sqlite3.OperationalError) -> str:
    """SQLite's message, with what its write failures usually mean."""
    text = str(exc)
    if text in ("disk I/O error", "database or disk is full"):
        return f"{text} (a full disk, a quota or a file-size limit)"
    return text


def _remove_sqlite_files(path: Path) -> None:
    """Remove a database file and its WAL/shared-memory siblings, where they exist."""
    for suffix in ("", "-wal", "-shm"):
        try:
            Path(f"{path}{suffix}").unlink(missing_ok=True)
        except OSError:  # e.g. a read-only folder: then nothing was created there either
            pass


def _connect(path: Path, create: bool, writable: bool = True, shown: Path | None = None) -> sqlite3.Connection:
    """Open ``path``; errors name ``shown`` (the journal the user asked for) when given."""
    mode = "rwc" if create else ("rw" if writable else "ro")
    try:
        # Autocommit mode: transactions are explicit (Journal._transaction), one per sample.
        conn = sqlite3.connect(f"{path.resolve().as_uri()}?mode={mode}", uri=True, isolation_level=None, timeout=10.0)
        if writable:
            conn.execute("PRAGMA journal_mode=WAL")
            # WAL + NORMAL survives a killed process (the case we promise); FULL adds an
            # fsync per commit for power loss, which costs little at a few samples a second.
            conn.execute("PRAGMA synchronous=FULL")
    except sqlite3.OperationalError as exc:
        raise InputError(shown or path, None, f"cannot open journal: {_reason(exc)}") from None
    except sqlite3.DatabaseError as exc:
        raise InputError(shown or path, None, f"not an arreg journal ({exc})") from None
    return conn


def _fsync_folder(folder: Path) -> None:
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _check_free_space(path: Path, planned_samples: int) -> None:
    folder = path.resolve().parent
    if not folder.is_dir():
        raise InputError(path, None, f"folder {folder} does not exist")
    free = shutil.disk_usage(folder).free
    need = MIN_FREE_BYTES + BYTES_PER_SAMPLE * max(planned_samples, 0)
    if free < need:
        raise InputError(path, None, f"not enough free disk space: {free / 1e6:.1f} MB free, "
                                     f"{need / 1e6:.1f} MB needed for {planned_samples} samples")
