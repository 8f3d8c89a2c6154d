"""Each streamed reading its own receive time (issue 16 part 5): a read that delivers several
records of a bird back-dates the earlier ones by the record period, never before the previous
read, strictly increasing per bird; ``t_read_s`` keeps the read's own time."""
import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.tracking.fob.driver import STANDARD_RATE_HZ, FobDriver
from arreg.tracking.fob.records import Format
from arreg.tracking.fob.transport import InProcessSerial
from arreg.tracking.readings import TrackerReadings
from arreg.tracking.receive_times import MIN_STEP_S
from tests.tracking.fob.conftest import fast_config, head_emulator
from tests.tracking.fob.test_driver_in_sync import ScriptedPort, _record


def _late_reads(birds, ert, report_rate=1, late_periods=4.5, reads=6):
    """Stream with a host that comes back ``late_periods`` record periods after each batch:
    every read after the first delivers several records of each bird."""
    emu = head_emulator(birds=birds, ert=ert)
    port = InProcessSerial(emu, timeout=0.1)
    fob = FobDriver(port, fast_config(birds=birds, ert=ert, report_rate=report_rate))
    fob.initialize()
    period = report_rate / emu.measurement_rate_hz
    batches = []
    stream = fob.readings()
    for _ in range(reads):
        batches.append(next(stream))
        port.sleep(late_periods * period)
    stream.close()
    return fob, period, batches


@pytest.mark.parametrize("birds, ert, report_rate", [(1, False, 1), (2, True, 1), (1, False, 2)])
def test_one_read_of_several_records_spaces_them_by_the_record_period(birds, ert, report_rate):
    fob, period, batches = _late_reads(birds, ert, report_rate)
    assert fob.record_period_s == pytest.approx(period)  # the device's rate, read at start-up
    assert fob.measurement_rate_hz != STANDARD_RATE_HZ  # (the emulator's count does not give 103.3 exactly)
    for previous, batch in zip(batches, batches[1:]):
        assert len(batch) >= 4 * birds  # the late host: several records of each bird in one read
        t_read = batch.t_read_s
        assert np.all(t_read == t_read[0])  # one read
        assert np.all(batch.t_host_s <= t_read) and np.all(batch.t_host_s >= previous.t_read_s[-1])
        for bird in batch.birds():
            t = batch.t_host_s[batch.bird == bird]
            assert len(set(t.tolist())) == len(t)
            assert_allclose(np.diff(t), period, rtol=1e-9)
            assert t[-1] == t_read[0]  # the last record of the read arrived at the read
        if birds > 1:  # a group (one record per bird) is one measurement: one stamp
            assert_allclose(batch.t_host_s[0::2], batch.t_host_s[1::2])
    every = TrackerReadings.concat(batches)
    for bird in every.birds():
        assert np.all(np.diff(every.of_bird(bird).t_host_s) > 0)  # strictly increasing across reads


def test_records_that_arrived_faster_than_the_period_stay_after_the_previous_read():
    """A burst (three records in one 10 ms read at 103.3 Hz) cannot all be a period apart
    without reaching before the previous read: the earliest is held at that read's stamp, one
    step after it, and the order is kept."""
    rng = np.random.default_rng(0)
    records = [_record(rng) for _ in range(4)]
    port = ScriptedPort([records[0], b"".join(records[1:])])  # each read advances 10 ms
    fob = FobDriver(port, fast_config(format=Format.POSITION_QUATERNION, measurement_rate_hz=STANDARD_RATE_HZ))
    fob.streaming = True
    first, burst = list(fob.readings(4))
    period = 1 / STANDARD_RATE_HZ
    t0, t1 = first.t_read_s[0], burst.t_read_s[0]
    assert first.t_host_s.tolist() == [t0]
    assert_allclose(burst.t_host_s, [t0 + MIN_STEP_S, t1 - period, t1])
    assert np.all(np.diff(np.concatenate([first.t_host_s, burst.t_host_s])) > 0)


def test_point_and_stream_share_one_increasing_clock_per_bird():
    emu = head_emulator(birds=2, ert=True)
    fob = FobDriver(InProcessSerial(emu, timeout=0.1), fast_config(birds=2, ert=True))
    fob.initialize()
    a = fob.point()
    b = TrackerReadings.concat(fob.readings(6))
    c = fob.point()
    every = TrackerReadings.concat([a, b, c])
    for bird in (2, 3):
        assert np.all(np.diff(every.of_bird(bird).t_host_s) > 0)
    assert_allclose(a.t_read_s, a.t_host_s)  # one record per bird: read when it arrived


def test_a_rate_given_in_the_config_is_not_asked_for():
    emu = head_emulator()
    fob = FobDriver(InProcessSerial(emu, timeout=0.1), fast_config(measurement_rate_hz=50.0, report_rate=2))
    fob.initialize()
    assert fob.record_period_s == pytest.approx(2 / 50.0)
    with pytest.raises(ValueError, match="measurement rate must be > 0 Hz"):
        fast_config(measurement_rate_hz=0.0)
