"""The header timestamp of a served reading: its acquisition time in seconds since 1970 UTC.

A sender that stamps its readings (OpenIGTLink: ``t_sender_s``) keeps its own stamp. A
device that sends none (the Flock of Birds) was stamped on the host clock when its bytes were
read (``t_host_s``, on :attr:`Tracker.clock`): that clock is mapped to wall-clock time
**once, at start**, so the stamps keep the host clock's steady pace (a wall clock stepped by
NTP during a session would otherwise put jumps into them). A ``sim://`` source's clock is
simulated; paced to real time (:mod:`.source`), it maps the same way.
"""
from __future__ import annotations

import math
import time
from typing import Callable


class WallClock:
    """``unix_s(t_host_s)``: a host-clock time as seconds since 1970 UTC (one offset, taken now)."""

    def __init__(self, host_clock: Callable[[], float], wall_clock: Callable[[], float] = time.time):
        self.offset_s = wall_clock() - host_clock()

    def unix_s(self, t_host_s: float) -> float:
        return t_host_s + self.offset_s

    def stamp(self, t_host_s: float, t_sender_s: float | None) -> float:
        """The sender's stamp when it gave one (not NaN), else the mapped host time."""
        if t_sender_s is not None and not math.isnan(t_sender_s):
            return t_sender_s
        return t_host_s + self.offset_s
