"""``frame_times.csv``: the host time of every frame of a saved video, beside it.

::

    frame,t_host_s
    0,1234.5678
    1,1234.6011

A live camera is not regular and a simulated one may drop frames, so a replay pairs each
frame with the tracker by this time, not by ``i / fps``. Written by the source exporter
(:mod:`arreg.app.pipeline.export`), read by the recording source.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from arreg.calib.atomic_write import atomic_write
from arreg.calib.errors import InputError

HEADER = "frame,t_host_s"


def write_frame_times(path: Path, times_s) -> None:
    with atomic_write(path) as f:
        f.write(HEADER + "\n" + "".join(f"{i},{float(t)!r}\n" for i, t in enumerate(times_s)))


def read_frame_times(path: Path) -> np.ndarray | None:
    """Host time of each frame (F,), or None without the file; InputError naming the line of
    a malformed or non-increasing row."""
    if not path.is_file():
        return None
    lines = path.read_text(encoding="utf-8").splitlines()
    if not lines or lines[0].strip() != HEADER:
        raise InputError(path, "line 1", f"header must be {HEADER}")
    times = []
    for n, line in enumerate(lines[1:], 2):
        try:
            i, t = line.split(",")
            if int(i) != n - 2:
                raise ValueError
            times.append(float(t))
        except ValueError:
            raise InputError(path, f"line {n}", "expected consecutive 'frame,t_host_s' rows") from None
        if not np.isfinite(times[-1]) or (len(times) > 1 and times[-1] <= times[-2]):
            raise InputError(path, f"line {n}", "frame time does not increase (frames must come in time order)")
    return np.array(times)
