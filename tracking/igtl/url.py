"""``igtl://HOST:PORT/DEVICE[?units=m|mm][&timeout=S]``: which OpenIGTLink device to read.

* ``HOST`` defaults to ``127.0.0.1`` and ``PORT`` to 18944 (PlusServer's and Slicer's
  OpenIGTLinkIF default); ``igtl:///ProbeToTracker`` is PlusServer on this machine.
* ``DEVICE`` is the message's device name (PLUS names a transform ``FromToTo``, e.g.
  ``ProbeToTracker``), percent-decoded; the header field holds 20 bytes, so a longer name can
  never arrive and is refused here.
* ``units`` is the unit of the sender's translations: ``mm`` (the default: OpenIGTLink's
  convention, PLUS and Slicer) or ``m``.
* ``timeout`` (seconds): how long the first message of ``DEVICE`` may take (and the connect).

A malformed URL is an :class:`~arreg.calib.errors.InputError` naming it (one line).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from urllib.parse import parse_qs, unquote, urlsplit

from arreg.calib.errors import InputError

SCHEME = "igtl"
DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 18944
DEVICE_NAME_BYTES = 20  # the header's char[20] device name field
UNITS_TO_M = {"mm": 1e-3, "m": 1.0}


@dataclass(frozen=True)
class IgtlUrl:
    """A parsed ``igtl://`` URL. ``timeout_s`` is None when the URL does not set one."""

    host: str
    port: int
    device: str
    units: str = "mm"
    timeout_s: float | None = None

    @property
    def m_per_unit(self) -> float:
        """Metres per unit of the sender's translations."""
        return UNITS_TO_M[self.units]

    @property
    def address(self) -> str:
        return f"{self.host}:{self.port}"

    def __str__(self) -> str:
        query = [] if self.units == "mm" else [f"units={self.units}"]
        query += [] if self.timeout_s is None else [f"timeout={self.timeout_s:g}"]
        return f"{SCHEME}://{self.address}/{self.device}" + ("?" + "&".join(query) if query else "")


def is_igtl_url(port: str) -> bool:
    return isinstance(port, str) and port.lower().startswith(f"{SCHEME}://")


def parse_igtl_url(url: str) -> IgtlUrl:
    """The :class:`IgtlUrl` of ``url``; :class:`InputError` naming the URL when it is malformed."""
    def bad(reason: str) -> InputError:
        return InputError(url, None, reason)

    if not is_igtl_url(url):
        raise bad(f"not an OpenIGTLink URL (expected {SCHEME}://HOST:PORT/DEVICE)")
    parts = urlsplit(url)
    try:
        port = parts.port
    except ValueError:
        raise bad("the port must be a number from 1 to 65535") from None
    if port == 0 or (port is None and parts.netloc.endswith(":")):
        raise bad("the port must be a number from 1 to 65535")
    device = unquote(parts.path.lstrip("/"))
    if not device:
        raise bad("no device name (expected igtl://HOST:PORT/DEVICE, e.g. igtl://127.0.0.1:18944/ProbeToTracker)")
    if "/" in device:
        raise bad(f"the device name {device!r} contains '/'")
    size = len(device.encode("utf-8"))
    if size > DEVICE_NAME_BYTES:
        raise bad(f"device name {device!r} is {size} bytes; OpenIGTLink's field holds {DEVICE_NAME_BYTES}")
    if parts.fragment:
        raise bad("unexpected '#' fragment")
    try:
        query = parse_qs(parts.query, keep_blank_values=True, strict_parsing=bool(parts.query))
    except ValueError:
        raise bad(f"malformed query {parts.query!r}") from None
    unknown = sorted(set(query) - {"units", "timeout"})
    if unknown:
        raise bad(f"unknown option(s) {', '.join(unknown)} (known: units, timeout)")
    if any(len(v) > 1 for v in query.values()):
        raise bad("an option is given twice")
    units = query.get("units", ["mm"])[0]
    if units not in UNITS_TO_M:
        raise bad(f"units must be mm or m, not {units!r}")
    timeout_s = None
    if "timeout" in query:
        try:
            timeout_s = float(query["timeout"][0])
        except ValueError:
            timeout_s = math.nan
        if not (math.isfinite(timeout_s) and timeout_s > 0):
            raise bad(f"timeout must be a positive number of seconds, not {query['timeout'][0]!r}")
    return IgtlUrl(parts.hostname or DEFAULT_HOST, DEFAULT_PORT if port is None else port, device, units, timeout_s)
