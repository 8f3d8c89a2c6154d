"""``arreg fob info|stream|record --port P`` against ``arreg emulate fob --link P``, no other flags, over a real pty."""
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from arreg.app.cli import main
from arreg.tracking.fob.log import read_log

REPO = Path(__file__).resolve().parents[3]


@pytest.fixture(scope="module")
def emulator_link(tmp_path_factory):
    link = tmp_path_factory.mktemp("fob") / "fob"
    proc = subprocess.Popen([sys.executable, "-m", "arreg.app.cli", "emulate", "fob", "--link", str(link)],
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().startswith(f"{link} -> /dev/pts/")
        yield str(link)
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=10)


def test_info_detects_the_erc(emulator_link, capsys):
    t0 = time.monotonic()
    assert main(["fob", "info", "--port", emulator_link, "--json"]) == 0
    assert time.monotonic() - t0 < 5.0  # not the 10 s hardware wait
    info = json.loads(capsys.readouterr().out)
    assert [u["model_id"] for u in info["units"]] == ["6DERC", "6DFOB"]
    assert [(f["address"], f["ert"], f["running"]) for f in info["flock"]] == [(1, True, True), (2, False, True)]


def test_stream_and_record(emulator_link, capsys, tmp_path):
    assert main(["fob", "stream", "--port", emulator_link, "--count", "5", "--json"]) == 0
    lines = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [d["bird"] for d in lines] == [2] * 5
    out = tmp_path / "track.csv"
    assert main(["fob", "record", "--port", emulator_link, "--count", "30", "-o", str(out)]) == 0
    log = read_log(out)
    assert len(log) == 30 and set(log.bird) == {2}
