"""Header stamps: the sender's own when it gave one, else the host time mapped to 1970 UTC once."""
import math

import pytest

from arreg.app.serve.stamps import WallClock


def test_host_times_map_to_wall_time_with_one_offset():
    host = iter([100.0])
    clock = WallClock(lambda: next(host), wall_clock=lambda: 1.75e9)
    assert clock.stamp(101.25, None) == pytest.approx(1.75e9 + 1.25)
    assert clock.stamp(101.25, math.nan) == pytest.approx(1.75e9 + 1.25)  # the sender left it unset
    assert clock.stamp(101.25, 1.6e9) == 1.6e9
