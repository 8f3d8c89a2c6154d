"""A model built for another receiver is refused unless forced; an unknown serial is said once."""
import pytest

from arreg.app.serve.checks import check_receiver_serial, source_receiver_serial
from arreg.calib.errors import InputError


def test_the_source_serial_comes_from_the_option_or_a_sim_lab():
    assert source_receiver_serial("sim://unc-lab?birds=2", None) == "UNC-RX-0417"
    assert source_receiver_serial("sim://unc-lab-receiver-b", None) == "UNC-RX-0522"
    assert source_receiver_serial("sim://unc-lab", "RX-9") == "RX-9"
    assert source_receiver_serial("sim://ideal", None) is None
    assert source_receiver_serial("igtl://127.0.0.1:18944/ProbeToTracker", None) is None
    assert source_receiver_serial("/dev/ttyUSB0", None) is None


def test_another_receiver_is_refused_naming_both_serials():
    with pytest.raises(InputError, match="model.npz: receiver_serial: model built for receiver UNC-RX-0417, "
                                         "but the source is receiver UNC-RX-0522.*--force"):
        check_receiver_serial("model.npz", {"receiver_serial": "UNC-RX-0417"}, "UNC-RX-0522", force=False)


def test_forced_or_unknown_serves_with_a_note():
    forced = check_receiver_serial("m.npz", {"receiver_serial": "A"}, "B", force=True)
    assert "serving anyway (--force)" in forced.note and "A" in forced.note and "B" in forced.note
    unknown = check_receiver_serial("m.npz", {"receiver_serial": "A"}, None, force=False)
    assert "receiver serial is unknown" in unknown.note
    assert "does not record" in check_receiver_serial("m.npz", {}, "B", force=False).note
    assert check_receiver_serial("m.npz", {"receiver_serial": "A"}, "A", force=False).note is None
