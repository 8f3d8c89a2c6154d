"""The added latency starts at the read, not at a reading's back-dated receive time (issue 16
part 5: the driver back-dates the earlier records of a read; ``t_read_s`` keeps the read's time,
the message stamps are the receive times)."""
import time

import numpy as np
import pytest

from arreg.app.serve.service import ServeOptions, Service
from arreg.app.serve.source import ServedSource
from arreg.tracking.readings import TrackerReadings


@pytest.mark.timeout(60)
def test_latency_is_measured_from_the_read_not_from_the_back_dated_stamp(models):
    with Service(ServeOptions(port="sim://unc-lab", model=str(models["lut"]), igtl_port=0)) as service:
        real = service.source
        # a real device's source (not paced): its readings' times are on time.monotonic
        service.source = ServedSource(real.tracker, "fob", real.birds, real.ert, real.measurement_rate_hz)
        t_read = time.monotonic()
        period = 0.0097
        batch = TrackerReadings(t_read - period * np.arange(3)[::-1], np.zeros(3, dtype=int),
                                np.tile([0.4, 0.0, 0.5], (3, 1)), np.tile([1.0, 0, 0, 0], (3, 1)),
                                t_read_s=np.full(3, t_read))
        service._serve_batch(batch)
        whole = service.latency.overall()
        assert whole["n"] == 3
        # from the read: well under the 19.4 ms the first record is back-dated by
        assert whole["max_ms"] < 2 * period * 1e3 - 5.0
