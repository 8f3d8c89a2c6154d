"""``arreg fob stream --json`` from a host that reads late: no two readings of a bird share ``t``
(issue 16 part 5; the pipeline counts a repeated stamp as a fault)."""
import json

import numpy as np
import pytest

from arreg.app.cli import main
from arreg.tracking.fob.transport import InProcessSerial


@pytest.fixture
def late_host(monkeypatch):
    """Every read of a streaming in-process Flock comes 35 ms (3-4 records) after the last."""
    read = InProcessSerial.read

    def late_read(self, size=1):
        if self.emulator.streaming is not None:
            self.sleep(0.035)
        return read(self, size)

    monkeypatch.setattr(InProcessSerial, "read", late_read)


@pytest.mark.parametrize("port", ["sim://ideal?seed=3", "sim://ideal?birds=2&ert=1&seed=3"])
def test_fob_stream_json_has_no_duplicate_t_when_reads_bring_several_records(late_host, capsys, port):
    assert main(["fob", "stream", "--port", port, "--count", "40", "--json"]) == 0
    lines = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert len(lines) == 40
    for bird in {d["bird"] for d in lines}:
        t = np.array([d["t"] for d in lines if d["bird"] == bird])
        assert len(set(t.tolist())) == len(t) and np.all(np.diff(t) > 0)
        # one record period (the emulator's 103.3 Hz) apart, as the device sent them
        np.testing.assert_allclose(np.median(np.diff(t)), 1 / 103.3, rtol=0.01)
