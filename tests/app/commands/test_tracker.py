"""``arreg tracker stream|record``: an OpenIGTLink device on a loopback sender, and the FOB path (sim://)."""
import json
import math
import threading
import time

import numpy as np
import pytest

from arreg.app.cli import main
from arreg.tracking.fob.log import FORMAT_ID, FORMAT_ID_SENDER, read_log
from tests.igtl_servers import LoopbackSender
from .parse_errors import parse_error

pytestmark = pytest.mark.timeout(60)


def _matrix(x_mm):
    m = np.eye(4)
    m[:3, 3] = [x_mm, 20.0, 300.0]
    return m


def _send_when_connected(sender, n, device="Probe", period_s=0.002):
    """Send ``n`` TRANSFORMs (x = 10 i mm, stamp 1000 + i s) once a client is connected."""
    def run():
        sender.wait_for_client()
        for i in range(n):
            sender.send_transform("Other", _matrix(-1))
            sender.send_transform(device, _matrix(10.0 * i), 1000.0 + i)
            time.sleep(period_s)
    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    return thread


def test_tracker_stream_json_lines_from_an_igtl_device(capsys):
    with LoopbackSender() as sender:
        _send_when_connected(sender, 8)
        assert main(["tracker", "stream", "--port", f"{sender.url_base}/Probe", "--count", "5", "--json"]) == 0
    lines = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert len(lines) == 5 and set(lines[0]) == {"t", "bird", "position_m", "quaternion_wxyz", "t_sender_s"}
    assert [d["position_m"][0] for d in lines] == pytest.approx([0.0, 0.01, 0.02, 0.03, 0.04])
    assert [d["t_sender_s"] for d in lines] == [1000.0 + i for i in range(5)]
    assert lines[0]["quaternion_wxyz"] == [1.0, 0.0, 0.0, 0.0] and lines[4]["t"] >= lines[0]["t"]


def test_tracker_record_writes_a_log_with_sender_stamps(tmp_path, capsys):
    out = tmp_path / "igtl.csv"
    with LoopbackSender() as sender:
        _send_when_connected(sender, 12)
        assert main(["tracker", "record", "--port", f"{sender.url_base}/Probe", "--count", "10",
                     "-o", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["rows"] == 10 and summary["error"] is None and summary["dropped"]["other_device"] >= 10
    log = read_log(out)
    assert log.meta["format"] == FORMAT_ID_SENDER and log.meta["device"] == "Probe"
    assert log.meta["port"] == f"{sender.url_base}/Probe" and log.meta["sender_units"] == "mm"
    np.testing.assert_allclose(log.readings.t_sender_s, 1000.0 + np.arange(10))
    np.testing.assert_allclose(log.readings.position_m[:, 0], 0.01 * np.arange(10), atol=1e-6)


def test_a_log_row_without_a_sender_stamp_reads_back_as_nan(tmp_path):
    out = tmp_path / "igtl.csv"
    with LoopbackSender() as sender:
        def run():
            sender.wait_for_client()
            sender.send_transform("Probe", _matrix(1.0))  # stamp 0: not set
            sender.send_transform("Probe", _matrix(2.0), 5.0)
        threading.Thread(target=run, daemon=True).start()
        assert main(["tracker", "record", "--port", f"{sender.url_base}/Probe", "--count", "2", "-o", str(out)]) == 0
    stamps = read_log(out).readings.t_sender_s
    assert math.isnan(stamps[0]) and stamps[1] == 5.0


def test_tracker_stream_on_the_fob_path(capsys):
    assert main(["tracker", "stream", "--port", "sim://unc-lab", "--count", "3", "--json"]) == 0
    lines = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert len(lines) == 3 and set(lines[0]) == {"t", "bird", "position_m", "quaternion_wxyz"}
    assert abs(np.linalg.norm(lines[0]["quaternion_wxyz"]) - 1) < 1e-6


def test_tracker_record_on_the_fob_path_keeps_the_old_format(tmp_path, capsys):
    out = tmp_path / "fob.csv"
    assert main(["tracker", "record", "--port", "sim://ideal", "--count", "4", "-o", str(out)]) == 0
    assert "wrote 4 readings" in capsys.readouterr().out
    log = read_log(out)
    assert log.meta["format"] == FORMAT_ID and log.meta["quaternion"] == "conjugate"
    assert log.readings.t_sender_s is None and len(log) == 4


@pytest.mark.parametrize("url, why", [
    ("igtl://127.0.0.1:18944/", "no device name"),
    ("igtl://127.0.0.1:99999/Probe", "port must be a number"),
    ("igtl://127.0.0.1/Probe?units=inch", "units must be mm or m"),
    ("igtl://127.0.0.1/" + "X" * 21, "holds 20"),
])
def test_bad_urls_exit_2_with_one_line(url, why, capsys):
    assert main(["tracker", "stream", "--port", url, "--count", "1"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"arreg: error: {url}: ") and why in err and err.count("\n") == 1


def test_nobody_listening_exits_2_with_one_line(capsys):
    with LoopbackSender() as sender:
        port = sender.port
    assert main(["tracker", "stream", "--port", f"igtl://127.0.0.1:{port}/Probe", "--timeout", "0.3"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"cannot connect to 127.0.0.1:{port} within 0.3 s" in err


def test_a_device_that_never_arrives_exits_2_naming_the_others(capsys):
    with LoopbackSender() as sender:
        _send_when_connected(sender, 3, device="ProbeToTracker")
        assert main(["tracker", "stream", "--port", f"{sender.url_base}/Stylus", "--timeout", "0.5"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "'Stylus'" in err and "'ProbeToTracker'" in err and "'Other'" in err


@pytest.mark.parametrize("argv, message", [
    (["tracker", "stream", "--port", "/no/such/port", "--count", "0"], "argument --count: must be >= 1, got 0"),
    (["tracker", "record", "--port", "/no/such/port", "-o", "x.log", "--timeout", "nan"], "argument --timeout: must be a finite"),
])
def test_numeric_options_are_bounded_at_parse_time(argv, message, capsys):
    """Issue 16 part 2: a count or number out of range is refused by argparse, naming the option,
    before any input is read (the inputs named here do not exist)."""
    assert message in parse_error(argv, capsys)
