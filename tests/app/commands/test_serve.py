"""``arreg serve`` through the command line: refusals in one line (exit 2), --force, a non-loopback
--igtl said on stderr, and SIGTERM: clients closed, pty removed, a summary, exit 0."""
import json
import os
import signal
import socket
import subprocess
import sys
import time

import pytest

from arreg.app.cli import main
from tests.app.serve.conftest import models  # noqa: F401 - the session fixture, shared
from .parse_errors import parse_error

SIM_B = "sim://unc-lab-receiver-b"  # another receiver (UNC-RX-0522) than the models' (UNC-RX-0417)


def _one_error_line(err: str) -> str:
    lines = [line for line in err.splitlines() if line.startswith("arreg: error:")]
    assert len(lines) == 1 and err.count("\n") == 1, err
    return lines[0]


@pytest.mark.timeout(30)
def test_a_model_of_another_receiver_is_refused_naming_both(models, capsys):
    assert main(["serve", "--port", SIM_B, "--model", str(models["lut"]), "--igtl", "0", "--duration", "1"]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert "UNC-RX-0417" in line and "UNC-RX-0522" in line and "--force" in line
    assert main(["serve", "--port", "sim://unc-lab", "--receiver-serial", "RX-OTHER", "--model", str(models["lut"]),
                 "--igtl", "0", "--duration", "1"]) == 2
    assert "RX-OTHER" in _one_error_line(capsys.readouterr().err)


@pytest.mark.timeout(30)
def test_force_serves_another_receivers_model_and_says_so(models, capsys):
    # 2.5 s: at least one status line a second even when a loaded machine is slow to start
    assert main(["serve", "--port", SIM_B, "--model", str(models["lut"]), "--igtl", "0", "--duration", "2.5",
                 "--force", "--json"]) == 0
    captured = capsys.readouterr()
    summary = json.loads(captured.out)
    assert summary["readings"] > 160 and summary["stopped_by"] == "duration"
    assert summary["receiver_serial"] == {"model": "UNC-RX-0417", "source": "UNC-RX-0522",
                                          "note": summary["notes"][0]}
    notes = [json.loads(line) for line in captured.err.splitlines() if line.startswith('{"note"')]
    assert any("serving anyway (--force)" in n["note"] for n in notes)
    statuses = [json.loads(line) for line in captured.err.splitlines() if line.startswith('{"igtl"')]
    assert statuses and statuses[-1]["readings_per_s"] > 80


@pytest.mark.timeout(30)
def test_a_non_loopback_igtl_address_is_said_on_stderr(models, capsys, monkeypatch):
    """Asked for 0.0.0.0 the service says it is reachable without authentication. (The test
    binds loopback only: the server is told 0.0.0.0 and listens on 127.0.0.1.)"""
    import arreg.tracking.igtl.server as server

    asked = []

    class LoopbackOnly(server.IgtlServer):
        def __init__(self, host, port, queue_messages):
            asked.append(host)
            super().__init__("127.0.0.1", port, queue_messages)
            self.loopback, self.address = False, f"{host}:{self.port}"

    monkeypatch.setattr(server, "IgtlServer", LoopbackOnly)
    assert main(["serve", "--port", "sim://unc-lab", "--model", str(models["lut"]), "--igtl", "0.0.0.0:0",
                 "--duration", "0.5"]) == 0
    err = capsys.readouterr().err
    assert asked == ["0.0.0.0"]
    assert "OpenIGTLink listens on 0.0.0.0:" in err and "no authentication and no encryption" in err


def test_the_default_listens_on_loopback_only():
    from arreg.app.commands.serve import DEFAULT_IGTL, igtl_address

    assert igtl_address(DEFAULT_IGTL) == ("127.0.0.1", 18944)
    assert igtl_address("18950") == ("127.0.0.1", 18950) and igtl_address("0.0.0.0:1") == ("0.0.0.0", 1)


@pytest.mark.timeout(30)
def test_the_port_in_use_a_taken_link_and_a_long_name_are_one_line(models, tmp_path, capsys):
    taken = socket.socket()
    taken.bind(("127.0.0.1", 0))
    taken.listen(1)
    try:
        assert main(["serve", "--port", "sim://unc-lab", "--model", str(models["lut"]),
                     "--igtl", str(taken.getsockname()[1]), "--duration", "1"]) == 2
        assert "in use" in _one_error_line(capsys.readouterr().err)
    finally:
        taken.close()
    regular = tmp_path / "fob"
    regular.write_text("not a link")
    assert main(["serve", "--port", "sim://unc-lab", "--model", str(models["lut"]), "--igtl", "0",
                 "--fob-link", str(regular), "--duration", "1"]) == 2
    assert "regular file" in _one_error_line(capsys.readouterr().err)
    assert main(["serve", "--port", "sim://unc-lab", "--model", str(models["lut"]), "--igtl", "0",
                 "--name", "ReceiverToTransmitter", "--duration", "1"]) == 2
    assert "at most 17" in _one_error_line(capsys.readouterr().err)


@pytest.mark.timeout(60)
def test_sigterm_closes_clients_removes_the_pty_and_exits_0(models, tmp_path):
    from tests.app.serve.clients import RecordingClient

    with socket.socket() as probe:  # a free loopback port for the child to listen on
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    link = tmp_path / "fob"
    child = subprocess.Popen(
        [sys.executable, "-m", "arreg.app.cli", "serve", "--port", "sim://unc-lab", "--model", str(models["lut"]),
         "--igtl", str(port), "--fob-link", str(link), "--json"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env={**os.environ, "OPENBLAS_NUM_THREADS": "1"})
    client = None
    try:
        deadline = time.monotonic() + 20
        while not link.is_symlink() and time.monotonic() < deadline and child.poll() is None:
            time.sleep(0.05)
        assert link.is_symlink()
        client = RecordingClient(port)
        client.wait_for("ReceiverToTracker", 250, timeout_s=15)  # > 2 s: status lines too
        child.send_signal(signal.SIGTERM)
        out, err = child.communicate(timeout=20)
    finally:
        if child.poll() is None:
            child.kill()
            child.communicate()
        if client is not None:
            client.close()
    assert child.returncode == 0, err
    assert not link.exists()
    summary = json.loads(out)
    assert summary["stopped_by"] == "interrupt" and summary["readings"] >= 250
    assert summary["igtl"]["clients"] == 0 and summary["igtl"]["connections"] == 1  # closed by the service
    statuses = [json.loads(line) for line in err.splitlines() if line.startswith("{")]
    assert statuses and all("latency_ms" in s for s in statuses if "note" not in s)


@pytest.mark.parametrize("argv, message", [
    (["serve", "--port", "/no/such/port", "--model", "none.npz", "--duration", "0"], "argument --duration: must be > 0"),
    (["serve", "--port", "/no/such/port", "--model", "none.npz", "--timeout", "-1"], "argument --timeout: must be > 0"),
])
def test_numeric_options_are_bounded_at_parse_time(argv, message, capsys):
    """Issue 16 part 2: a count or number out of range is refused by argparse, naming the option,
    before any input is read (the inputs named here do not exist)."""
    assert message in parse_error(argv, capsys)
