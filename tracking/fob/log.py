"""The timestamped tracker log written by ``arreg fob record`` and replayed by the pipeline.

Format: UTF-8 CSV. Leading ``#`` lines carry metadata as ``# key=value`` (at least
``format=arreg-fob-log-1``, ``frame=receiver2transmitter``, ``units=m``, ``clock=monotonic``,
``quaternion=conjugate|as-is``, ``port=...``); then the header and one row per record::

    # format=arreg-fob-log-1
    t_host_s,bird,x,y,z,qw,qx,qy,qz
    12.345678,2,0.401,0.003,0.519,0.993,0.003,0.114,0.008

* ``t_host_s``: host monotonic clock at receipt of the record (seconds, the clock the
  video capture stamps its frames with), non-decreasing;
* ``bird``: FBB address (0 = standalone);
* ``x y z``: receiver origin in the transmitter frame, metres; ``q``: unit quaternion
  ``q_receiver2transmitter`` (w, x, y, z).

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
from arreg.tracking.fob.driver import FobDriver, FobError
from arreg.tracking.fob.numeric_csv import read_numeric_csv, unit_quaternions
from arreg.tracking.readings import TrackerReadings

FORMAT_ID = "arreg-fob-log-1"
HEADER = ("t_host_s", "bird", "x", "y", "z", "qw", "qx", "qy", "qz")
_ROW = "%.6f,%d,%.6f,%.6f,%.6f,%.7f,%.7f,%.7f,%.7f\n"


@dataclass(frozen=True)
class TrackerLog:
    """A tracker log: its readings (one batch, receiver2transmitter) and its ``# key=value`` metadata."""

    readings: TrackerReadings
    meta: dict[str, str] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.readings)


class LogWriter:
    """Write reading batches to an open text file; ``meta`` goes into the comment header."""

    def __init__(self, handle: IO[str], meta: dict[str, str]):
        self.handle = handle
        self.rows = 0
        lines = [f"# format={FORMAT_ID}", "# frame=receiver2transmitter", "# units=m", "# clock=monotonic"]
        lines += [f"# {k}={v}" for k, v in meta.items()]
        handle.write("\n".join(lines) + "\n" + ",".join(HEADER) + "\n")

    def write(self, readings: TrackerReadings) -> None:
        """One row per reading (formats with position and orientation)."""
        if readings.position_m is None or readings.quat_wxyz is None:
            raise ValueError("a tracker log needs readings with position and orientation")
        if (readings.src, readings.dst) != ("receiver", "transmitter"):
            raise ValueError(f"a tracker log holds receiver2transmitter, not {readings.src}2{readings.dst}")
        p, q = readings.position_m, readings.quat_wxyz
        self.handle.write("".join(_ROW % (t, b, *pi, *qi)
                                  for t, b, pi, qi in zip(readings.t_host_s.tolist(), readings.bird.tolist(),
                                                          p.tolist(), q.tolist())))
        self.rows += len(readings)


@dataclass(frozen=True)
class RecordingSummary:
    """What :func:`record_log` wrote, and how the link behaved meanwhile."""

    output: str
    rows: int
    reinitialisations: int
    resyncs: int
    events: list[dict]  # the driver's recovery events (:meth:`RecoveryEvent.to_json`)
    error: str | None  # the device failure that ended the recording, if one did

    def to_json(self) -> dict:
        return asdict(self)


def record_log(fob: FobDriver, path: str | os.PathLike, count: int | None = None, port: str = "",
               on_readings: Callable[[TrackerReadings], None] | None = None) -> RecordingSummary:
    """Stream ``count`` readings (or until Ctrl-C / SIGTERM as KeyboardInterrupt) into a log at ``path``.

    A recording is precious: when the driver gives up mid-recording (:class:`FobError`), what
    was read is still written, complete, and the summary carries the error. ``port`` goes
    into the metadata; ``on_readings`` sees each batch once it is written.
    """
    lost = None
    with atomic_write(path, "w", encoding="utf-8") as handle:
        writer = LogWriter(handle, {"port": port, "quaternion": fob.config.quaternion,
                                    "birds": ",".join(map(str, fob.config.addresses))})
        try:
            for batch in fob.readings(count):
                writer.write(batch)
                if on_readings is not None:
                    on_readings(batch)
        except KeyboardInterrupt:
            pass  # a normal end of recording: keep what was read
        except FobError as exc:
            lost = exc  # the driver could not recover: keep what was read
    health = fob.health()
    return RecordingSummary(str(path), writer.rows, fob.reinitialisations, health["resyncs"], health["events"],
                            None if lost is None else str(lost))


def read_log(path: str | Path) -> TrackerLog:
    """Parse a tracker log; any malformed line is an :class:`InputError` naming it."""
    a, linenos, meta = read_numeric_csv(path, HEADER, "tracker log")
    if meta.get("format") != FORMAT_ID:
        raise InputError(path, None, f"not an arreg tracker log (no '# format={FORMAT_ID}' line)")
    bad = np.flatnonzero(np.diff(a[:, 0]) < 0)
    if bad.size:
        raise InputError(path, f"line {linenos[bad[0] + 1]}", "time goes backwards")
    quat = unit_quaternions(path, a[:, 5:9], linenos)
    return TrackerLog(TrackerReadings(a[:, 0], a[:, 1].astype(int), a[:, 2:5], quat), meta)
