"""A correction belongs to one receiver's coils: the model's receiver serial against the source's.

The model file records the serial it was built for (``metadata["receiver_serial"]``, from
the collection's ``receiver_serial:`` comment; :mod:`arreg.calib.correction.provenance`). The
source's serial is the ``--receiver-serial`` given, else, for ``sim://LAB``, the simulated
lab's receiver; a Flock of Birds does not report one and an OpenIGTLink sender sends none.
Applied to another receiver a correction is worse than none, so a mismatch is refused
unless forced; an unknown serial on either side cannot be compared and is said once.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from urllib.parse import urlparse

from arreg.calib.errors import InputError

UNKNOWN = "unknown"


@dataclass(frozen=True)
class SerialCheck:
    model_serial: str
    source_serial: str | None  # None: not known
    note: str | None  # one line for stderr (unknown serial, or a forced mismatch), else None

    def to_json(self) -> dict:
        return {"model": self.model_serial, "source": self.source_serial, "note": self.note}


def source_receiver_serial(port: str, given: str | None) -> str | None:
    """The serial of the receiver behind ``port``: ``given``, else a ``sim://LAB``'s, else None."""
    if given:
        return given
    if not port.startswith("sim://"):
        return None
    parsed = urlparse(port)
    name = parsed.netloc + parsed.path or "ideal"
    if name == "ideal":  # the perfect tracker has no receiver
        return None
    from arreg.tracking.resources import lab_path
    from arreg.tracking.sim.lab import Lab

    return Lab.from_toml(lab_path(name)).receiver_serial


def check_receiver_serial(model_path: str | os.PathLike, model_metadata: dict, source_serial: str | None,
                          force: bool) -> SerialCheck:
    """Compare; a mismatch without ``force`` is an :class:`InputError` naming both serials."""
    ours = str(model_metadata.get("receiver_serial", UNKNOWN))
    if source_serial is None or source_serial == UNKNOWN:
        return SerialCheck(ours, None, f"the source's receiver serial is unknown (give --receiver-serial): "
                                       f"not checked against the model's ({ours})")
    if ours == UNKNOWN:
        return SerialCheck(ours, source_serial, f"{os.fspath(model_path)} does not record its receiver serial: "
                                                f"not checked against the source's ({source_serial})")
    if ours == source_serial:
        return SerialCheck(ours, source_serial, None)
    what = f"model built for receiver {ours}, but the source is receiver {source_serial}"
    if not force:
        raise InputError(model_path, "receiver_serial", f"{what} (a correction belongs to one receiver; "
                                                        f"--force serves it anyway)")
    return SerialCheck(ours, source_serial, f"{what}: serving anyway (--force)")
