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

The file is written atomically (:func:`arreg.calib.atomic_write.atomic_write`): it appears
complete when recording ends (count reached, Ctrl-C or SIGTERM), never half-written.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Iterable

import numpy as np

from arreg.calib.errors import InputError
from arreg.tracking.fob.numeric_csv import read_numeric_csv

FORMAT_ID = "arreg-fob-log-1"
HEADER = ("t_host_s", "bird", "x", "y", "z", "qw", "qx", "qy", "qz")


@dataclass
class TrackerLog:
    """Rows of a tracker log: t (N,), bird (N,), position_m (N, 3), quat_wxyz (N, 4)."""

    t_host_s: np.ndarray
    bird: np.ndarray
    position_m: np.ndarray
    quat_wxyz: np.ndarray
    meta: dict[str, str] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.t_host_s)


class LogWriter:
    """Write rows to an open text file; ``meta`` goes into the comment header."""

    def __init__(self, handle: IO[str], meta: dict[str, str]):
        self.handle = handle
        self.rows = 0
        lines = [f"# format={FORMAT_ID}", "# frame=receiver2transmitter", "# units=m", "# clock=monotonic"]
        lines += [f"# {k}={v}" for k, v in meta.items()]
        handle.write("\n".join(lines) + "\n" + ",".join(HEADER) + "\n")

    def write(self, readings: Iterable) -> None:
        """Rows for :class:`~arreg.tracking.fob.driver.FobReading` objects (position and orientation formats)."""
        for r in readings:
            p, q = r.position_m, r.quat_wxyz
            self.handle.write(f"{r.t_host_s:.6f},{r.bird},{p[0]:.6f},{p[1]:.6f},{p[2]:.6f},"
                              f"{q[0]:.7f},{q[1]:.7f},{q[2]:.7f},{q[3]:.7f}\n")
            self.rows += 1


def read_log(path: str | Path) -> TrackerLog:
    """Parse a tracker log; any malformed line is an :class:`InputError` naming it."""
    a, linenos, meta = read_numeric_csv(path, HEADER, "tracker log")
    if meta.get("format") != FORMAT_ID:
        raise InputError(path, None, f"not an arreg tracker log (no '# format={FORMAT_ID}' line)")
    bad = np.flatnonzero(np.diff(a[:, 0]) < 0)
    if bad.size:
        raise InputError(path, f"line {linenos[bad[0] + 1]}", "time goes backwards")
    return TrackerLog(a[:, 0], a[:, 1].astype(int), a[:, 2:5], a[:, 5:9], meta)
