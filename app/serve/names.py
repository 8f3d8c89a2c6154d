"""OpenIGTLink device names of the served transforms: ``NAME`` (corrected) and ``NAMERaw`` (as read).

The header's device-name field is ``char[20]`` (OpenIGTLink protocol, "Message Structure"),
so ``NAME`` + ``Raw`` must fit in 20 bytes of ASCII: ``NAME`` is at most 17. Issue 14's
``ReceiverToTransmitter`` is 21 bytes alone and cannot be sent at all; the default is
``ReceiverToTracker`` (17: PLUS's ``FromToTo`` naming, ``Tracker`` being the tracker's own
frame, here the transmitter), whose raw twin ``ReceiverToTrackerRaw`` is exactly 20.

With several birds each needs its own name: ``NAME`` must then contain ``{bird}``, replaced
by the bird's FBB address (default ``Bird{bird}ToTracker``: ``Bird2ToTrackerRaw``).
"""
from __future__ import annotations

from dataclasses import dataclass

from arreg.calib.errors import InputError

DEVICE_NAME_BYTES = 20
RAW_SUFFIX = "Raw"
DEFAULT_NAME = "ReceiverToTracker"
DEFAULT_NAME_BIRDS = "Bird{bird}ToTracker"


@dataclass(frozen=True)
class DeviceNames:
    corrected: str
    raw: str


def device_names(name: str | None, birds: list[int]) -> dict[int, DeviceNames]:
    """The device names by bird address; an :class:`InputError` (field ``--name``) when a
    name does not fit the 20-byte field, is not printable ASCII, or several birds share one."""
    several = len(birds) > 1
    template = name if name is not None else (DEFAULT_NAME_BIRDS if several else DEFAULT_NAME)
    if several and "{bird}" not in template:
        raise InputError(None, "--name", f"{len(birds)} birds need one name each: put {{bird}} in the name "
                                         f"(e.g. {DEFAULT_NAME_BIRDS}), not {template!r}")
    out = {}
    for bird in birds:
        corrected = template.replace("{bird}", str(bird))
        raw = corrected + RAW_SUFFIX
        if not corrected or not all(0x21 <= ord(c) <= 0x7E for c in corrected):
            raise InputError(None, "--name", f"{corrected!r} must be printable ASCII without spaces")
        if len(raw) > DEVICE_NAME_BYTES:
            raise InputError(None, "--name", f"{raw!r} is {len(raw)} bytes; OpenIGTLink device names hold "
                                             f"{DEVICE_NAME_BYTES}, so NAME may have at most "
                                             f"{DEVICE_NAME_BYTES - len(RAW_SUFFIX)} (Raw is appended)")
        out[bird] = DeviceNames(corrected, raw)
    return out
