"""serve_fob: the simulated-lab flock served on a pty from Python, no command line."""
import threading

import pytest

from arreg.calib.errors import InputError
from arreg.tracking.fob.driver import FobDriver
from arreg.tracking.fob.serve import serve_fob

from .conftest import fast_config


def test_serve_fob_until_stopped_and_its_summary(tmp_path):
    link, stop, ready = tmp_path / "fob", threading.Event(), threading.Event()
    out = {}
    server = threading.Thread(target=lambda: out.update(summary=serve_fob(
        link, stop, lab="ideal", trajectory="still", ert=False, on_ready=lambda pty, emu: ready.set())))
    server.start()
    try:
        assert ready.wait(10)
        with FobDriver(str(link), fast_config()) as fob:
            fob.initialize()
            assert abs(fob.point().position_m[0, 2] - 0.5) < 1e-3
    finally:
        stop.set()
        server.join(10)
    s = out["summary"]
    assert s.link == str(link) and s.slave_name.startswith("/dev/pts/") and not link.exists()
    assert s.bytes_in > 0 and s.bytes_out > 0 and s.vanished == 0 and s.to_json()["garbage_bytes"] == 0


def test_bad_settings_are_input_errors_and_no_link_is_made(tmp_path):
    with pytest.raises(InputError, match="options"):
        serve_fob(tmp_path / "fob", threading.Event(), birds=0)
    with pytest.raises(InputError, match="none.toml"):
        serve_fob(tmp_path / "fob", threading.Event(), lab=str(tmp_path / "none.toml"))
    assert not (tmp_path / "fob").exists()
