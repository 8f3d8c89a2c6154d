"""open_tracker: igtl:// is an IgtlTracker; any other port a detected, initialised FOB that keeps the contract."""
import pytest

from arreg.calib.errors import InputError
from arreg.tracking.fob.driver import FobDriver, FobError
from arreg.tracking.tracker_port import TrackerError, open_tracker


def test_a_sim_port_is_a_detected_fob_keeping_the_contract():
    with open_tracker("sim://ideal?birds=2&ert=1") as fob:
        assert isinstance(fob, FobDriver) and fob.config.ert and fob.config.addresses == [2, 3]
        batch = next(fob.readings(2))
        assert batch.t_host_s[-1] <= fob.clock() and batch.t_sender_s is None
        assert fob.meta() == {"port": "sim://ideal?birds=2&ert=1", "quaternion": "conjugate", "birds": "2,3"}
        health = fob.health()
        assert health["events"] == [] and set(health["dropped"]) == {"implausible", "distrusted"}
    assert issubclass(FobError, TrackerError)


def test_fob_options_reach_the_driver_and_bad_ones_are_input_errors():
    with open_tracker("sim://ideal", quaternion="as-is") as fob:
        assert fob.config.quaternion == "as-is"
    with pytest.raises(InputError, match="hemisphere"):
        open_tracker("sim://ideal", hemisphere="sideways")
    with pytest.raises(InputError, match="receiver2transmitter only"):
        open_tracker("sim://ideal", src="marker", dst="tracker")
