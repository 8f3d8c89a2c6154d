"""ReceiveTimes: one receive time per reading of a read, honest and strictly increasing per sensor."""
import numpy as np
from numpy.testing import assert_allclose

from arreg.tracking.receive_times import MIN_STEP_S, ReceiveTimes, periods_behind


def test_periods_behind_counts_the_later_records_of_the_same_sensor():
    assert periods_behind([0, 0, 0], 0.01) == [0.02, 0.01, 0.0]
    # group mode: one record per bird per measurement; a group shares its stamp
    assert_allclose(periods_behind([2, 3, 2, 3], 0.01), [0.01, 0.01, 0.0, 0.0])
    assert periods_behind([], 0.01) == []


def test_back_dated_by_periods_but_never_before_the_previous_read():
    times = ReceiveTimes()
    times.not_before(0.0)
    assert_allclose(times.stamps(0.1, [0, 0, 0], [0.02, 0.01, 0.0]), [0.08, 0.09, 0.1])
    # the next read came 15 ms later with three records: the first cannot be older than 0.1
    t = times.stamps(0.115, [0, 0, 0], [0.02, 0.01, 0.0])
    assert_allclose(t, [0.1 + MIN_STEP_S, 0.105, 0.115])  # its tie with 0.1 broken by one step
    assert np.all(np.diff(np.concatenate([[0.1], t])) > 0)


def test_ties_are_broken_per_sensor_in_order():
    times = ReceiveTimes()
    t = times.stamps(1.0, [1, 2, 1, 2], [0.0, 0.0, 0.0, 0.0])  # no period known: all at the read
    assert_allclose(t, [1.0, 1.0, 1.0 + MIN_STEP_S, 1.0 + MIN_STEP_S])
    assert len(times.stamps(1.5, [], [])) == 0  # an empty read still moves the floor
    assert_allclose(times.stamps(1.6, [1], [0.5]), [1.5])


def test_stamps_survive_the_tracker_logs_microseconds():
    times = ReceiveTimes()
    t = times.stamps(12345.6789995, [0] * 5, [0.0] * 5)
    assert len({f"{v:.6f}" for v in t}) == 5
