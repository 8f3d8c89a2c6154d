"""``arreg emulate fob``: a Flock of Birds on a pty, served until SIGTERM, with injected faults."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from arreg.app.cli import main
from arreg.tracking.fob.driver import FobConfig, FobDriver

REPO = Path(__file__).resolve().parents[3]
# A standalone bird on a pty: no AUTO-CONFIG waits, and the pty refuses the RTS pulse anyway.
STANDALONE = FobConfig(rts_reset=False)


def _emulate(link, *options) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "arreg.app.cli", "emulate", "fob", "--link", str(link), "--lab",
                             "ideal", "--no-ert", *options],
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_emulate_fob_serves_a_pty_until_sigterm(tmp_path):
    link = tmp_path / "fob"
    proc = _emulate(link, "--trajectory", "still")
    try:
        line = proc.stdout.readline()
        assert line.startswith(f"{link} -> /dev/pts/")
        with FobDriver(str(link), STANDALONE) as fob:
            fob.initialize()
            r = fob.point()
        assert r.bird.tolist() == [0] and abs(r.position_m[0, 2] - 0.5) < 1e-3
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=10)
    assert proc.returncode == 0 and not os.path.lexists(link)
    assert "bytes in" in proc.stderr.read()


@pytest.mark.slow
def test_emulate_fob_fault_options_vanish_and_garbage(tmp_path):
    """``arreg emulate fob --fault-vanish AT:DUR --fault-garbage RATE``: the driver rides through both."""
    link = tmp_path / "fob"
    proc = _emulate(link, "--fault-vanish", "1.0:1.0", "--fault-garbage", "5")
    try:
        assert proc.stdout.readline().startswith(f"{link} -> /dev/pts/")
        with FobDriver(str(link), STANDALONE) as fob:
            fob.initialize()
            t_end = time.monotonic() + 3.5
            last_t = None
            for batch in fob.readings():
                last_t = batch.t_host_s[-1]
                if time.monotonic() > t_end:
                    break
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=10)
    kinds = {e.kind for e in fob.events}
    assert "port-lost" in kinds and fob.reopenings == 1
    lost = next(e for e in fob.events if e.kind == "port-lost")
    assert lost.first_record_t_s is not None and last_t > lost.first_record_t_s
    err = proc.stderr.read()
    assert proc.returncode == 0 and "port vanished 1 time(s)" in err and " 0 garbage" not in err


def test_emulate_fob_rejects_a_bad_fault_window(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_:  # an argparse type: refused while parsing
        main(["emulate", "fob", "--link", str(tmp_path / "fob"), "--lab", "ideal", "--fault-vanish", "2"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert "argument --fault-vanish" in err and "expected START:DURATION" in err
    assert not (tmp_path / "fob").exists()


@pytest.mark.timeout(60)
def test_emulate_plus_serves_both_devices_until_sigterm(capsys):
    """``arreg emulate plus --port 0``: the two igtl:// URLs on stdout, then ``arreg tracker stream``
    reads each device (mm on the wire, metres out, the optical clock's offset in its stamps)."""
    import json

    proc = subprocess.Popen([sys.executable, "-m", "arreg.app.cli", "emulate", "plus", "--port", "0", "--lab", "undistorted",
                             "--offset-ms", "30"], cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        em_url, optical_url = proc.stdout.readline().split()
        assert em_url.endswith("/EMSensorToTracker") and optical_url.endswith("/MarkerToTracker")
        for url in (em_url, optical_url):
            capsys.readouterr()
            assert main(["tracker", "stream", "--port", url, "--count", "5", "--json"]) == 0
            lines = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
            assert len(lines) == 5 and all(0.2 < sum(v * v for v in r["position_m"]) ** 0.5 < 3.0 for r in lines)
            assert all(abs(r["t_sender_s"] - time.time()) < 5 for r in lines)  # seconds since 1970
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=10)
    assert proc.returncode == 0 and "stopped after" in proc.stderr.read()


def test_emulate_plus_refuses_bad_options_in_one_line(capsys):
    for argv, line in ((["--volume", "1,2,3"], "argument --volume: expected 6 comma-separated metres, got '1,2,3'"),
                       (["--port", "70000"], "argument --port: must be <= 65535, got 70000")):
        with pytest.raises(SystemExit) as exit_:  # argparse types: refused while parsing
            main(["emulate", "plus", *argv])
        assert exit_.value.code == 2
        assert capsys.readouterr().err.splitlines()[-1] == f"arreg emulate plus: error: {line}"
    assert main(["emulate", "plus", "--move", "0.9,0.4"]) == 2
    assert capsys.readouterr().err == "arreg: error: --move: expected 0 < SHORTEST <= LONGEST seconds, got 0.9,0.4\n"
