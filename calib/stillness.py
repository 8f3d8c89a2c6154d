"""Still periods of a hand-held body, from its pose streams: where a freehand collection takes
its stations.

A person moving a rigid body between stations holds it still for about half a second at each;
a station is taken from such a hold. A reading is *still* when the body's linear speed is below
``max_speed_m_s`` and its angular speed below ``max_angular_speed_rad_s``, each measured over a
``baseline_s`` baseline (:func:`arreg.calib.clock_offset.speeds`) so that the trackers' noise is
divided rather than differentiated. The defaults:

* ``max_speed_m_s = 0.02`` (20 mm/s): hand tremor (~0.1 mm at ~9 Hz, under 1 mm/s over the
  baseline) and the EM tracker's noise over 0.1 s (a few mm/s at 1 m, spikes near 15 mm/s at
  0.25 mm per axis) stay below it; 0.5 s at that speed moves the body 10 mm, inside the
  paper's 20 mm tracker noise cut-off;
* ``max_angular_speed_rad_s = 0.05`` (2.9 deg/s): 0.5 s at it turns the body 1.4 deg, inside
  the paper's 0.05 (2.9 deg) orientation cut-off, well above tremor (0.01 deg at 9 Hz);
* ``baseline_s = 0.1``.

A station window needs every stream still (:func:`still_mask` per stream, ANDed on one time
base) for ``min_duration_s`` (0.5 s by default; :func:`still_windows`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from arreg.calib.clock_offset import speeds

MAX_SPEED_M_S = 0.02
MAX_ANGULAR_SPEED_RAD_S = 0.05
BASELINE_S = 0.1
MIN_DURATION_S = 0.5


@dataclass(frozen=True)
class Thresholds:
    """What counts as still (see the module docstring for the defaults' reasons)."""

    max_speed_m_s: float = MAX_SPEED_M_S
    max_angular_speed_rad_s: float = MAX_ANGULAR_SPEED_RAD_S
    baseline_s: float = BASELINE_S


def still_mask(t_s: ArrayLike, position_m: ArrayLike, quat_wxyz: ArrayLike, t_eval_s: ArrayLike,
               thresholds: Thresholds = Thresholds()) -> np.ndarray:
    """(K,) bool: the stream (N,), (N, 3), (N, 4) is still at each of ``t_eval_s`` (K,).

    A time less than half a baseline from either end of the stream is not still (its speed is
    not measured over the whole baseline).
    """
    t = np.asarray(t_s, float)
    te = np.asarray(t_eval_s, float)
    if len(t) < 2:
        return np.zeros(len(te), bool)
    v, w = speeds(t, position_m, quat_wxyz, te, thresholds.baseline_s)
    half = 0.5 * thresholds.baseline_s
    covered = (te - half >= t[0]) & (te + half <= t[-1])
    return covered & (v <= thresholds.max_speed_m_s) & (w <= thresholds.max_angular_speed_rad_s)


def still_windows(t_s: ArrayLike, still: ArrayLike, min_duration_s: float = MIN_DURATION_S
                  ) -> list[tuple[int, int]]:
    """Runs of consecutive still times lasting at least ``min_duration_s``.

    Parameters
    ----------
    t_s : (K,) increasing times.
    still : (K,) bool, e.g. :func:`still_mask` of every stream ANDed.

    Returns ``(first, last)`` index pairs (inclusive) of each run with ``t[last] - t[first] >=
    min_duration_s``, in time order.
    """
    t = np.asarray(t_s, float)
    s = np.asarray(still, bool)
    edges = np.diff(np.concatenate([[0], s.astype(np.int8), [0]]))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1
    return [(int(a), int(b)) for a, b in zip(starts, stops) if t[b] - t[a] >= min_duration_s]
