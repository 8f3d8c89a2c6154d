"""Tracker log format and the ``arreg fob`` / ``arreg emulate fob`` commands."""
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.app.cli import main
from arreg.calib.errors import InputError
from arreg.tracking.fob.driver import FobDriver
from arreg.tracking.fob.log import read_log

from .conftest import fast_config

REPO = Path(__file__).resolve().parents[3]
SIM = "sim://ideal?birds=2&ert=1&seed=3"


def test_fob_stream_json_lines(capsys):
    assert main(["fob", "stream", "--port", SIM, "--count", "6", "--json"]) == 0
    lines = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert len(lines) == 6 and [d["bird"] for d in lines[:2]] == [2, 3]
    assert set(lines[0]) == {"t", "bird", "position_m", "quaternion_wxyz"}
    assert abs(np.linalg.norm(lines[0]["quaternion_wxyz"]) - 1) < 1e-6
    assert lines[2]["t"] > lines[0]["t"]


def test_fob_info_json_and_table(capsys):
    assert main(["fob", "info", "--port", SIM, "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert [u["model_id"] for u in info["units"]] == ["6DERC", "6DFOB", "6DFOB"]
    assert main(["fob", "info", "--port", SIM]) == 0
    assert "6DERC" in capsys.readouterr().out


def test_fob_record_writes_a_replayable_log(tmp_path, capsys):
    out = tmp_path / "track.csv"
    assert main(["fob", "record", "--port", SIM, "--count", "50", "-o", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    log = read_log(out)
    assert summary["rows"] == len(log) == 50
    assert log.meta["frame"] == "receiver2transmitter" and set(log.bird) == {2, 3}
    assert np.all(np.diff(log.t_host_s) >= 0)
    assert_allclose(np.linalg.norm(log.quat_wxyz, axis=1), 1, atol=1e-6)
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".part")]


def test_read_log_rejects_bad_lines(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("# format=arreg-fob-log-1\nt_host_s,bird,x,y,z,qw,qx,qy,qz\n1,2,0,0,0,1,0,0\n")
    with pytest.raises(InputError, match="line 3: expected 9 fields, got 8"):
        read_log(path)
    path.write_text("t_host_s,bird,x,y,z,qw,qx,qy,qz\n")
    with pytest.raises(InputError, match="not an arreg tracker log"):
        read_log(path)


def test_missing_port_exits_2_with_one_line(capsys, tmp_path):
    assert main(["fob", "info", "--port", str(tmp_path / "nope")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.endswith("no such serial port") and "\n" not in err


def test_emulate_fob_serves_a_pty_until_sigterm(tmp_path):
    link = tmp_path / "fob"
    proc = subprocess.Popen([sys.executable, "-m", "arreg.app.cli", "emulate", "fob", "--link", str(link), "--lab", "ideal",
                             "--no-ert", "--trajectory", "still"],
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        assert line.startswith(f"{link} -> /dev/pts/")
        with FobDriver(str(link), fast_config()) as fob:
            fob.initialize()
            r = fob.point()[0]
        assert r.bird == 0 and abs(r.position_m[2] - 0.5) < 1e-3
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=10)
    assert proc.returncode == 0 and not os.path.lexists(link)
    assert "bytes in" in proc.stderr.read()


def test_record_keeps_what_was_read_when_the_device_is_lost(tmp_path, monkeypatch, capsys):
    """A recording is precious: a driver that gives up mid-recording ends it with one error
    line and a non-zero exit, and the readings taken so far are in the log, complete."""
    from arreg.tracking.fob.driver import FobError

    real = FobDriver.readings

    def failing(self, count=None):
        for i, reading in enumerate(real(self, None)):
            if i == 25:
                raise FobError("port P did not recover within 30 s after port-lost")
            yield reading

    monkeypatch.setattr(FobDriver, "readings", failing)
    out = tmp_path / "track.csv"
    assert main(["fob", "record", "--port", "sim://unc-lab", "-o", str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "recording stopped after 25 readings (kept in" in err[0] and "port-lost" in err[0]
    assert len(read_log(out)) == 25
