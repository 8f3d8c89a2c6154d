"""Freehand collection over OpenIGTLink: --resume continues the session, and misuse is one line."""
import json

import numpy as np
import pytest

from arreg.app.cli import main
from arreg.app.collection.journal import Journal
from arreg.tracking.resources import lab_path
from arreg.tracking.sim.lab import Lab
from arreg.tracking.sim.plus_server import EM_DEVICE, OPTICAL_DEVICE, PlusStandIn, StandInConfig


def _collect(server, journal, samples, *extra):
    return main(["collect", "--port", server.url(EM_DEVICE), "--truth", server.url(OPTICAL_DEVICE), "--samples",
                 str(samples), "--journal", str(journal), "--still", "0.3s", "--warmup", "3s", "--no-progress",
                 "--quiet-stations", "--json", *extra])


@pytest.mark.slow
@pytest.mark.timeout(120)
def test_resume_continues_a_freehand_session_and_keeps_what_was_committed(tmp_path, capsys):
    lab = Lab.from_toml(lab_path("undistorted"))
    config = StandInConfig(seed=5, offset_s=0.02, dwell_s=0.45, move_s=(0.25, 0.4))
    journal = tmp_path / "j.sqlite"
    with PlusStandIn(lab, config, port=0) as server:
        assert _collect(server, journal, 4) == 0
        first = json.loads(capsys.readouterr().out)
        with Journal.open(journal, writable=False) as j:
            before = [r.tracker.copy() for r in j.samples()]
        # another truth device on --resume contradicts the session: one line, the journal untouched
        assert main(["collect", "--port", server.url(EM_DEVICE), "--truth", server.url("Other"), "--samples", "6",
                     "--journal", str(journal), "--resume", "--no-progress"]) == 2
        assert "--resume with --truth" in capsys.readouterr().err
        assert _collect(server, journal, 6, "--resume") == 0
        resumed = json.loads(capsys.readouterr().out)
    assert first["committed"] == 4 and resumed["committed"] == 6 and resumed["taken_this_run"] == 2
    with Journal.open(journal, writable=False) as j:
        after = j.samples()
        assert j.meta()["resumed"] == 1
    assert len(after) == 6 and all(np.array_equal(a.tracker, b) for a, b in zip(after, before))


@pytest.mark.parametrize("argv, message", [
    (["--port", "igtl://127.0.0.1:1/EM"], "--truth: an igtl:// --port pairs with a truth stream"),
    (["--port", "igtl://127.0.0.1:1/EM", "--truth", "igtl://127.0.0.1:1/M", "--max-skew", "0"],
     "--max-skew: must be positive"),
    (["--port", "igtl://127.0.0.1:1/EM", "--truth", "igtl://127.0.0.1:1/M", "--still", "soon"], "--still"),
    (["--port", "igtl://127.0.0.1:1/", "--truth", "igtl://127.0.0.1:1/M"], "no device name"),
])
def test_freehand_misuse_is_one_line_before_any_connection(argv, message, tmp_path, capsys):
    journal = tmp_path / "j.sqlite"
    assert main(["collect", *argv, "--samples", "3", "--journal", str(journal), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err
    assert not journal.exists()
