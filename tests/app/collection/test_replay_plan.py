"""The host side of a replayed plan: each sample read in its window of the emulator's schedule."""
import numpy as np
import pytest


class _FakeClock:
    def __init__(self, t_s: float):
        self.t_s = t_s

    def __call__(self) -> float:
        return self.t_s

    def sleep(self, seconds: float) -> None:
        assert seconds >= 0
        self.t_s += seconds


class _Truth:
    def __init__(self):
        self.rows = []

    def seek(self, index: int) -> None:
        self.rows.append(index)


def test_scheduled_operator_reads_each_sample_in_its_window_and_skips_unreachable_ones():
    from arreg.app.collection.replay_plan import LATE_S, ReplayPlan, ScheduledOperator

    plan = ReplayPlan("unc-lab", 0, samples=4, dwell_s=0.5, settle_s=0.1, tracker_readings=11, truth_readings=3)
    clock, truth = _FakeClock(100.0 + 1.25), _Truth()  # device time 1.25 s: sample 2 is being held
    op = ScheduledOperator(plan, truth, np.repeat([0, 1, 3], 3), clock_origin_s=100.0, clock=clock, sleep=clock.sleep)
    assert op.order([0, 1, 2, 3]) == [3, 0, 1, 2]  # sample 2's read window (1.1 s) has passed: 3 is next
    assert op.prepare(3) and clock.t_s - 100.0 == pytest.approx(1.6) and truth.rows == [6]
    assert op.prepare(0) and clock.t_s - 100.0 == pytest.approx(2.1)  # the next cycle's sample 0
    assert not op.prepare(2)  # no truth rows: nobody could reach it
    clock.t_s = 100.0 + 2.6 + LATE_S / 2  # slightly late for sample 1 (2.6 s): still read now
    assert op.prepare(1) and clock.t_s - 100.0 == pytest.approx(2.6 + LATE_S / 2) and truth.rows == [6, 0, 3]
    clock.t_s = 100.0 + 2.6 + 2 * LATE_S  # too late: wait a cycle
    assert op.prepare(1) and clock.t_s - 100.0 == pytest.approx(4.6)


def test_replay_operator_reads_each_samples_own_log_rows():
    from arreg.app.collection.replay_plan import ReplayOperator

    truth = _Truth()
    op = ReplayOperator(truth, np.array([0, 0, 0, 2, 2, 2, 3, 3, 3]))  # sample 1 unreachable: not in the log
    assert op.prepare(2) and op.prepare(0) and not op.prepare(1) and op.prepare(3) and not op.prepare(4)
    assert truth.rows == [3, 0, 6]
