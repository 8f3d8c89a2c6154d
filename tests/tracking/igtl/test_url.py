"""``igtl://HOST:PORT/DEVICE[?units=m|mm][&timeout=S]``: defaults, and one-line errors naming the URL."""
import pytest

from arreg.calib.errors import InputError
from arreg.tracking.igtl.url import DEFAULT_PORT, IgtlUrl, parse_igtl_url


def test_a_full_url_and_its_defaults():
    assert parse_igtl_url("igtl://10.0.0.2:18945/ProbeToTracker?units=m&timeout=2.5") == IgtlUrl(
        "10.0.0.2", 18945, "ProbeToTracker", "m", 2.5)
    url = parse_igtl_url("igtl:///StylusTipToTracker")
    assert (url.host, url.port, url.units, url.timeout_s) == ("127.0.0.1", DEFAULT_PORT, "mm", None)
    assert url.m_per_unit == 1e-3 and parse_igtl_url("igtl://h/D?units=m").m_per_unit == 1.0
    assert parse_igtl_url("igtl://localhost/My%20Probe").device == "My Probe"


def test_str_round_trips():
    for text in ("igtl://127.0.0.1:18944/Probe", "igtl://h:5/D?units=m&timeout=0.5"):
        assert str(parse_igtl_url(text)) == text


def test_twenty_bytes_is_the_longest_device_name():
    assert parse_igtl_url("igtl://h/" + "A" * 20).device == "A" * 20
    with pytest.raises(InputError, match="21 bytes.*holds 20"):
        parse_igtl_url("igtl://h/" + "A" * 21)


@pytest.mark.parametrize("url, why", [
    ("igtl://127.0.0.1:18944/", "no device name"),
    ("igtl://127.0.0.1:18944", "no device name"),
    ("igtl://h:notaport/D", "port must be a number"),
    ("igtl://h:70000/D", "port must be a number"),
    ("igtl://h:0/D", "port must be a number"),
    ("igtl://h:/D", "port must be a number"),
    ("igtl://h/D?units=cm", "units must be mm or m"),
    ("igtl://h/D?timeout=-1", "timeout must be a positive"),
    ("igtl://h/D?timeout=soon", "timeout must be a positive"),
    ("igtl://h/D?rate=5", "unknown option"),
    ("igtl://h/D?units=m&units=mm", "given twice"),
    ("igtl://h/A/B", "contains '/'"),
    ("tcp://h/D", "not an OpenIGTLink URL"),
])
def test_a_bad_url_is_one_line_naming_it(url, why):
    with pytest.raises(InputError, match=why) as err:
        parse_igtl_url(url)
    assert str(err.value).startswith(url + ": ") and "\n" not in str(err.value)
