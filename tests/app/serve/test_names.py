"""Device names fit OpenIGTLink's 20-byte field with Raw appended, one per bird."""
import pytest

from arreg.app.serve.names import DEFAULT_NAME, device_names
from arreg.calib.errors import InputError


def test_the_default_and_its_raw_twin_fit_the_field():
    names = device_names(None, [0])
    assert names[0].corrected == DEFAULT_NAME == "ReceiverToTracker"
    assert names[0].raw == "ReceiverToTrackerRaw" and len(names[0].raw) == 20


def test_issue_14s_name_is_refused_in_one_line():
    with pytest.raises(InputError, match="ReceiverToTransmitterRaw' is 24 bytes.*at most 17") as info:
        device_names("ReceiverToTransmitter", [0])
    assert "\n" not in str(info.value) and str(info.value).startswith("--name")


def test_several_birds_need_their_address_in_the_name():
    names = device_names(None, [1, 2])
    assert [names[b].raw for b in (1, 2)] == ["Bird1ToTrackerRaw", "Bird2ToTrackerRaw"]
    assert device_names("Head{bird}", [2, 3])[3].corrected == "Head3"
    with pytest.raises(InputError, match="2 birds need one name each"):
        device_names("ProbeToTracker", [1, 2])


@pytest.mark.parametrize("bad", ["", "Probe Tracker", "Sondé"])
def test_names_outside_printable_ascii_are_refused(bad):
    with pytest.raises(InputError, match="printable ASCII"):
        device_names(bad, [0])
