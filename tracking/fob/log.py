"""The timestamped tracker log written by ``arreg fob|tracker record`` and replayed by the pipeline.

Format: UTF-8 CSV. Leading ``#`` lines carry metadata as ``# key=value`` (at least
``format=...``, ``frame=receiver2transmitter``, ``units=m``, ``clock=monotonic`` and the
tracker's own :meth:`~arreg.tracking.tracker_port.Tracker.meta`: ``port=...``, and for a
Flock of Birds ``quaternion=conjugate|as-is``, ``birds=...``; for OpenIGTLink ``device=...``,
``sender_units=mm|m``); then the header and one row per record::

    # format=arreg-fob-log-1
    t_host_s,bird,x,y,z,qw,qx,qy,qz
    12.345678,2,0.401,0.003,0.519,0.993,0.003,0.114,0.008

Two format ids, one per header, both read: ``arreg-fob-log-1`` (the columns above: a
device without its own stamps, the FOB) and ``arreg-tracker-log-2``, which adds a last
column ``t_sender_s`` (the sender's stamp, seconds since 1970 UTC; ``0`` where a reading
has none, OpenIGTLink's own "not set", read back as NaN) for readings that carry it (OpenIGTLink). A FOB log is unchanged, byte for byte,
so every reader of version 1 still reads it; a log with the extra column says so in its id,
so an older arreg refuses it with "not an arreg tracker log" instead of misreading a row.

* ``t_host_s``: host monotonic clock at receipt of the record (seconds, the clock the
  video capture stamps its frames with), non-decreasing;
* ``bird``: FBB address (0 = standalone);
* ``x y z``: receiver origin in the transmitter frame, metres; ``q``: unit quaternion
  ``q_receiver2transmitter`` (w, x, y, z);
* ``t_sender_s`` (``arreg-tracker-log-2`` only): the sender's stamp of the reading.

The writer takes :class:`~arreg.tracking.readings.TrackerReadings` batches as the driver
yields them; the reader gives one batch back. The file is a boundary: the reader rejects a
quaternion whose norm is off by more than the written digits explain and normalises the
rest, so nothing downstream normalises again.

The file is written atomically (:func:`arreg.calib.atomic_write.atomic_write`): it appears
complete when recording ends (count reached, Ctrl-C or SIGTERM), never half-written.
"""
from __future__ import annotations

import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import IO, Callable

import numpy as np

from arreg.calib.atomic_write import atomic_write
from arreg.calib.errors import InputError
from arreg.tracking.fob.numeric_csv import read_numeric_csv, unit_quaternions
from arreg.tracking.readings import TrackerReadings
from arreg.tracking.tracker_error import TrackerError

FORMAT_ID = "arreg-fob-log-1"
FORMAT_ID_SENDER = "arreg-tracker-log-2"
HEADER = ("t_host_s", "bird", "x", "y", "z", "qw", "qx", "qy", "qz")
HEADERS = {FORMAT_ID: HEADER, FORMAT_ID_SENDER: HEADER + ("t_sender_s",)}
_ROW = "%.6f,%d,%.6f,%.6f,%.6f,%.7f,%.7f,%.7f,%.7f"


@dataclass(frozen=True)
class TrackerLog:
    """A tracker log: its readings (one batch, receiver2transmitter) and its ``# key=value`` metadata."""

    readings: TrackerReadings
    meta: dict[str, str] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.readings)


class LogWriter:
    """Write reading batches to an open text file; ``meta`` goes into the comment header.

    ``sender_stamps``: write the ``t_sender_s`` column (format ``arreg-tracker-log-2``);
    every batch must then carry ``t_sender_s``, and without it none may.
    """

    def __init__(self, handle: IO[str], meta: dict[str, str], sender_stamps: bool = False):
        self.handle = handle
        self.rows = 0
        self.sender_stamps = sender_stamps
        format_id = FORMAT_ID_SENDER if sender_stamps else FORMAT_ID
        lines = [f"# format={format_id}", "# frame=receiver2transmitter", "# units=m", "# clock=monotonic"]
        lines += [f"# {k}={v}" for k, v in meta.items() if k not in ("format", "frame", "units", "clock")]
        handle.write("\n".join(lines) + "\n" + ",".join(HEADERS[format_id]) + "\n")

    def write(self, readings: TrackerReadings) -> None:
        """One row per reading (formats with position and orientation)."""
        if readings.position_m is None or readings.quat_wxyz is None:
            raise ValueError("a tracker log needs readings with position and orientation")
        if (readings.src, readings.dst) != ("receiver", "transmitter"):
            raise ValueError(f"a tracker log holds receiver2transmitter, not {readings.src}2{readings.dst}")
        if (readings.t_sender_s is not None) != self.sender_stamps:
            raise ValueError("this log was opened " + ("with" if self.sender_stamps else "without")
                             + " a t_sender_s column; these readings " + ("lack" if self.sender_stamps else "have")
                             + " sender stamps")
        p, q = readings.position_m, readings.quat_wxyz
        columns = [readings.t_host_s.tolist(), readings.bird.tolist(), p.tolist(), q.tolist()]
        if self.sender_stamps:
            stamps = np.nan_to_num(readings.t_sender_s, nan=0.0).tolist()  # 0: not set (CSV cells are finite)
            rows = (_ROW % (t, b, *pi, *qi) + f",{ts:.6f}\n" for t, b, pi, qi, ts in zip(*columns, stamps))
        else:
            rows = (_ROW % (t, b, *pi, *qi) + "\n" for t, b, pi, qi in zip(*columns))
        self.handle.write("".join(rows))
        self.rows += len(readings)


def write_log(path: str | os.PathLike, readings: TrackerReadings, meta: dict) -> None:
    """One batch of readings as a whole tracker log at ``path``, atomically; ``meta`` values
    become strings in the header, and the ``t_sender_s`` column is there when the readings carry it."""
    with atomic_write(path, "w", encoding="utf-8") as handle:
        writer = LogWriter(handle, {k: str(v) for k, v in meta.items()}, sender_stamps=readings.t_sender_s is not None)
        if len(readings):
            writer.write(readings)


@dataclass(frozen=True)
class RecordingSummary:
    """What :func:`record_log` wrote, and how the link behaved meanwhile."""

    output: str
    rows: int
    reinitialisations: int
    resyncs: int
    events: list[dict]  # the driver's recovery events (:meth:`RecoveryEvent.to_json`)
    error: str | None  # the device failure that ended the recording, if one did
    dropped: dict = field(default_factory=dict)  # the tracker's health()["dropped"]: reason -> count

    def to_json(self) -> dict:
        return asdict(self)


def record_log(tracker, path: str | os.PathLike, count: int | None = None, port: str = "",
               on_readings: Callable[[TrackerReadings], None] | None = None) -> RecordingSummary:
    """Stream ``count`` readings of any :class:`~arreg.tracking.tracker_port.Tracker` (or until
    Ctrl-C / SIGTERM as KeyboardInterrupt) into a log at ``path``.

    A recording is precious: when the driver gives up mid-recording (a :class:`TrackerError`,
    e.g. :class:`~arreg.tracking.fob.driver.FobError`), what was read is still written,
    complete, and the summary carries the error. The header records ``tracker.meta()``
    (``port``, when given, replaces its port); the ``t_sender_s`` column is written when the
    first batch carries sender stamps. ``on_readings`` sees each batch once it is written.
    """
    lost = None
    meta = {**tracker.meta(), **({"port": port} if port else {})}
    with atomic_write(path, "w", encoding="utf-8") as handle:
        writer = None
        try:
            for batch in tracker.readings(count):
                if writer is None:
                    writer = LogWriter(handle, meta, sender_stamps=batch.t_sender_s is not None)
                writer.write(batch)
                if on_readings is not None:
                    on_readings(batch)
        except KeyboardInterrupt:
            pass  # a normal end of recording: keep what was read
        except TrackerError as exc:
            lost = exc  # the driver could not recover: keep what was read
        finally:
            if writer is None:  # nothing read: still a valid, empty log
                writer = LogWriter(handle, meta)
    health = tracker.health()
    return RecordingSummary(str(path), writer.rows, health.get("reinitialisations", 0), health.get("resyncs", 0),
                            health["events"], None if lost is None else str(lost), health.get("dropped", {}))


def _declared_format(path: str | Path) -> str | None:
    """The ``# format=`` of the comment lines before the header (None: unreadable or absent;
    :func:`read_numeric_csv` then says what is wrong)."""
    try:
        with open(path, encoding="utf-8") as handle:
            for line in handle:
                if not line.startswith("#"):
                    return None
                key, sep, value = line[1:].strip().partition("=")
                if sep and key.strip() == "format":
                    return value.strip()
    except (OSError, UnicodeDecodeError):
        return None
    return None


def read_log(path: str | Path) -> TrackerLog:
    """Parse a tracker log (either format id); any malformed line is an :class:`InputError` naming it."""
    header = HEADERS.get(_declared_format(path), HEADER)
    a, linenos, meta = read_numeric_csv(path, header, "tracker log")
    if meta.get("format") not in HEADERS:
        raise InputError(path, None, f"not an arreg tracker log (no '# format={FORMAT_ID}' "
                                     f"or '# format={FORMAT_ID_SENDER}' line)")
    bad = np.flatnonzero(np.diff(a[:, 0]) < 0)
    if bad.size:
        raise InputError(path, f"line {linenos[bad[0] + 1]}", "time goes backwards")
    quat = unit_quaternions(path, a[:, 5:9], linenos)
    t_sender = np.where(a[:, 9] == 0, np.nan, a[:, 9]) if len(header) > len(HEADER) else None
    return TrackerLog(TrackerReadings(a[:, 0], a[:, 1].astype(int), a[:, 2:5], quat, t_sender_s=t_sender), meta)
