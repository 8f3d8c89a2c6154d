"""``arreg fob info|stream|record``: in process (``sim://``) and against ``arreg emulate fob`` over a real pty."""
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.app.cli import main
from arreg.tracking.fob.driver import FobDriver, FobError
from arreg.tracking.fob.log import read_log
from .parse_errors import parse_error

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
    assert log.meta["frame"] == "receiver2transmitter" and set(log.readings.bird) == {2, 3}
    assert np.all(np.diff(log.readings.t_host_s) >= 0)
    assert_allclose(np.linalg.norm(log.readings.quat_wxyz, axis=1), 1, atol=1e-6)
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".part")]


def test_missing_port_exits_2_with_one_line(capsys, tmp_path):
    assert main(["fob", "info", "--port", str(tmp_path / "nope")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.endswith("no such serial port") and "\n" not in err


def test_record_keeps_what_was_read_when_the_device_is_lost(tmp_path, monkeypatch, capsys):
    """A recording is precious: a driver that gives up mid-recording ends it with one error
    line and a non-zero exit, and the readings taken so far are in the log, complete."""
    real = FobDriver.readings

    def failing(self, count=None):
        n = 0
        for batch in real(self, None):
            if n + len(batch) >= 25:
                yield batch[:25 - n]
                raise FobError("port P did not recover within 30 s after port-lost")
            n += len(batch)
            yield batch

    monkeypatch.setattr(FobDriver, "readings", failing)
    out = tmp_path / "track.csv"
    assert main(["fob", "record", "--port", "sim://unc-lab", "-o", str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "recording stopped after 25 readings (kept in" in err[0] and "port-lost" in err[0]
    assert len(read_log(out)) == 25


@pytest.fixture(scope="module")
def emulator_link(tmp_path_factory):
    """``arreg emulate fob --link P`` with no other flags (an ERT flock of one bird)."""
    link = tmp_path_factory.mktemp("fob") / "fob"
    proc = subprocess.Popen([sys.executable, "-m", "arreg.app.cli", "emulate", "fob", "--link", str(link)],
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().startswith(f"{link} -> /dev/pts/")
        yield str(link)
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=10)


def test_info_detects_the_erc_over_a_pty_without_flags(emulator_link, capsys):
    t0 = time.monotonic()
    assert main(["fob", "info", "--port", emulator_link, "--json"]) == 0
    assert time.monotonic() - t0 < 5.0  # not the 10 s hardware wait
    info = json.loads(capsys.readouterr().out)
    assert [u["model_id"] for u in info["units"]] == ["6DERC", "6DFOB"]
    assert [(f["address"], f["ert"], f["running"]) for f in info["flock"]] == [(1, True, True), (2, False, True)]


@pytest.mark.slow
def test_stream_and_record_over_a_pty_without_flags(emulator_link, capsys, tmp_path):
    assert main(["fob", "stream", "--port", emulator_link, "--count", "5", "--json"]) == 0
    lines = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [d["bird"] for d in lines] == [2] * 5
    out = tmp_path / "track.csv"
    assert main(["fob", "record", "--port", emulator_link, "--count", "30", "-o", str(out)]) == 0
    log = read_log(out)
    assert len(log) == 30 and set(log.readings.bird) == {2}


@pytest.mark.parametrize("argv, message", [
    (["fob", "stream", "--port", "/no/such/port", "--count", "0"], "argument --count: must be >= 1, got 0"),
    (["fob", "stream", "--port", "/no/such/port", "--count", "-3"], "argument --count: must be >= 1, got -3"),
    (["fob", "record", "--port", "/no/such/port", "-o", "x.log", "--count", "-1"], "argument --count: must be >= 1"),
    (["fob", "info", "--port", "/no/such/port", "--birds", "0"], "argument --birds: must be >= 1"),
    (["fob", "info", "--port", "/no/such/port", "--baud", "1"], "argument --baud: invalid choice"),
    (["fob", "info", "--port", "/no/such/port", "--hemisphere", "up"], "argument --hemisphere: invalid choice"),
    (["fob", "info", "--port", "/no/such/port", "--autoconfig-wait", "0"], "argument --autoconfig-wait: must be > 0"),
])
def test_numeric_options_are_bounded_at_parse_time(argv, message, capsys):
    """Issue 16 part 2: a count or number out of range is refused by argparse, naming the option,
    before any input is read (the inputs named here do not exist)."""
    assert message in parse_error(argv, capsys)


def test_the_command_s_fob_names_are_the_driver_s():
    from arreg.app.commands import fob
    from arreg.tracking.fob.commands import HEMISPHERES, MAX_ADDRESS

    assert fob.HEMISPHERE_NAMES == tuple(HEMISPHERES) and fob.MAX_BIRDS == max(MAX_ADDRESS.values())


def test_a_flock_that_cannot_take_the_birds_names_the_option(capsys):
    assert main(["fob", "stream", "--port", "sim://unc-lab", "--birds", "20", "--count", "1"]) == 2
    assert capsys.readouterr().err.startswith("arreg: error: --birds/--ert: ")


def test_a_missing_port_is_named_not_blamed_on_options(tmp_path, capsys):
    port = tmp_path / "no-such-port"
    assert main(["fob", "info", "--port", str(port)]) == 2
    assert capsys.readouterr().err == f"arreg: error: {port}: no such serial port\n"
