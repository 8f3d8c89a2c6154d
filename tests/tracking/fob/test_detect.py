"""Detection of the flock layout before configuring it (in-process, simulated clock)."""
import logging

import pytest

from arreg.tracking.fob import commands as cmd
from arreg.tracking.fob.detect import FlockLayout, detect, open_detected

from .conftest import pushed_port


@pytest.mark.parametrize("birds, ert, addressing, expected", [
    (1, False, "normal", FlockLayout(True, False, 1, "normal", "6DFOB")),
    (1, True, "normal", (False, True, 1, "normal", "6DERC", [2])),
    (3, False, "normal", (False, False, 3, "normal", "6DFOB", [1, 2, 3])),
    (2, True, "normal", (False, True, 2, "normal", "6DERC", [2, 3])),
    (18, True, "expanded", (False, True, 18, "expanded", "6DERC", list(range(2, 20)))),
])
def test_detect_layouts(birds, ert, addressing, expected):
    port = pushed_port(birds=birds, ert=ert, standalone=None if birds > 1 or ert else True, addressing=addressing)
    found = detect(port)
    if isinstance(expected, FlockLayout):
        assert found == expected
    else:
        assert (found.standalone, found.ert, found.birds, found.addressing, found.master_model,
                found.sensor_addresses) == expected


def test_detect_a_flock_of_one_bird_without_ert_is_not_standalone():
    found = detect(pushed_port(birds=1, ert=False, standalone=False))
    assert not found.standalone and found.birds == 1 and found.sensor_addresses == [1]


def test_detect_stops_a_running_stream_first():
    port = pushed_port()
    port.write(cmd.stream())
    port.read(100)
    assert detect(port).standalone


def test_open_detected_configures_without_being_told(caplog):
    port = pushed_port(birds=2, ert=True)
    with caplog.at_level(logging.INFO):
        fob = open_detected(port, rts_reset=False)
    assert fob.config.ert and fob.config.birds == 2 and fob.config.autoconfig_wait_after_s is None
    assert 0.6 - 1e-9 <= fob.autoconfig_s < 1.0  # measured by polling the flock status, not VRPN's 10 s
    assert fob.point().bird.tolist() == [2, 3]
    fob.close()
    explicit = open_detected(pushed_port(birds=2, ert=True), birds=1, autoconfig_wait=0.2, rts_reset=False)
    assert explicit.config.addresses == [2] and explicit.autoconfig_s == 0.2
    explicit.close()
