"""Flock of Birds RS-232 commands: the byte table and builders.

One table, :data:`COMMANDS`, gives every command byte and how many data bytes follow
it; the driver builds commands from it and the emulator parses with it. CHANGE VALUE's
data length depends on the parameter (see :mod:`arreg.tracking.fob.examine`).

Where the bytes and data lengths come from (the Flock manual PDF itself was not readable
from here):

* ANGLE ALIGN1 ``J`` 12 (sines and cosines), ANGLE ALIGN2 ``q`` 6 (angles), REFERENCE
  FRAME1 ``H`` 12, REFERENCE FRAME2 ``r`` 6, SYNC ``A`` 1 (mode 255 answers 4 bytes),
  NEXT TRANSMITTER ``0`` 1: Ascension's CBIRD host program (``sercmds.c``, 1996); the
  same bytes in Atamai's ``flock.h`` and libflock's ``flock_command.h``.
* POSITION OFFSET ``K`` 6 (3 position words): the laserBIRD manual's OFFSET command (same
  command set); the Flock drivers above do not send it.
* BORESIGHT ``u`` / BORESIGHT REMOVE ``v`` (no data), METAL ``s`` (2) / METAL ERROR ``t``:
  the fact sheet only; none of the public drivers found sends them.

Addressing: a command for one bird of a flock is prefixed with RS232 TO FBB:

* normal (addresses 1..14): ``0xF0 + addr``;
* expanded (1..30): ``0xF0 + addr`` for 1..15, ``0xE0 + addr - 16`` for 16..30;
* super-expanded (1..126): ``0xA0`` then the address byte.
"""
from __future__ import annotations

from dataclasses import dataclass

from arreg.tracking.fob.examine import PARAMETERS
from arreg.tracking.fob.records import Format


@dataclass(frozen=True)
class Command:
    name: str
    byte: int
    n_data: int  # -1: CHANGE VALUE, length from the parameter table


COMMANDS = {c.byte: c for c in (
    Command("POINT", 0x42, 0),
    Command("STREAM", 0x40, 0),
    Command("STREAM STOP", 0x3F, 0),
    Command("RUN", 0x46, 0),
    Command("SLEEP", 0x47, 0),
    Command("POSITION", 0x56, 0),
    Command("ANGLES", 0x57, 0),
    Command("MATRIX", 0x58, 0),
    Command("POSITION/ANGLES", 0x59, 0),
    Command("POSITION/MATRIX", 0x5A, 0),
    Command("QUATERNION", 0x5C, 0),
    Command("POSITION/QUATERNION", 0x5D, 0),
    Command("EXAMINE VALUE", 0x4F, 1),
    Command("CHANGE VALUE", 0x50, -1),
    Command("HEMISPHERE", 0x4C, 2),
    Command("REPORT RATE 1", 0x51, 0),
    Command("REPORT RATE 2", 0x52, 0),
    Command("REPORT RATE 8", 0x53, 0),
    Command("REPORT RATE 32", 0x54, 0),
    Command("FBB RESET", 0x2F, 0),
    Command("NEXT TRANSMITTER", 0x30, 1),
    Command("BUTTON MODE", 0x4D, 1),
    Command("BUTTON READ", 0x4E, 0),
    Command("ANGLE ALIGN1", 0x4A, 12),
    Command("ANGLE ALIGN2", 0x71, 6),
    Command("REFERENCE FRAME1", 0x48, 12),
    Command("REFERENCE FRAME2", 0x72, 6),
    Command("BORESIGHT", 0x75, 0),
    Command("BORESIGHT REMOVE", 0x76, 0),
    Command("POSITION OFFSET", 0x4B, 6),
    Command("METAL", 0x73, 2),
    Command("METAL ERROR", 0x74, 0),
    Command("SYNC", 0x41, 1),
    Command("XON", 0x11, 0),
    Command("XOFF", 0x13, 0),
)}
BY_NAME = {c.name: c for c in COMMANDS.values()}

FORMAT_COMMAND = {Format.POSITION: 0x56, Format.ANGLES: 0x57, Format.MATRIX: 0x58,
                  Format.POSITION_ANGLES: 0x59, Format.POSITION_MATRIX: 0x5A,
                  Format.QUATERNION: 0x5C, Format.POSITION_QUATERNION: 0x5D}
FORMAT_OF_COMMAND = {b: f for f, b in FORMAT_COMMAND.items()}
REPORT_RATE_COMMAND = {1: 0x51, 2: 0x52, 8: 0x53, 32: 0x54}
REPORT_RATE_OF_COMMAND = {b: r for r, b in REPORT_RATE_COMMAND.items()}

#: HEMISPHERE data bytes (axis code, sign), manual p. 61.
HEMISPHERES = {"forward": b"\x00\x00", "aft": b"\x00\x01", "upper": b"\x0c\x01",
               "lower": b"\x0c\x00", "left": b"\x06\x01", "right": b"\x06\x00"}
HEMISPHERE_OF_CODE = {v: k for k, v in HEMISPHERES.items()}
ADDRESSING_MODES = {"normal": 0, "expanded": 1, "super-expanded": 3}
MAX_ADDRESS = {"normal": 14, "expanded": 30, "super-expanded": 126}

SUPER_EXPANDED_PREFIX = 0xA0


def command(name: str, data: bytes = b"") -> bytes:
    """Bytes of the command called ``name`` (as in :data:`COMMANDS`) with its data."""
    c = BY_NAME[name]
    if c.n_data >= 0 and len(data) != c.n_data:
        raise ValueError(f"{name} takes {c.n_data} data bytes, got {len(data)}")
    return bytes([c.byte]) + bytes(data)


def to_fbb(address: int, mode: str = "normal") -> bytes:
    """RS232 TO FBB prefix addressing the next command to the bird at ``address``."""
    if mode not in MAX_ADDRESS:
        raise ValueError(f"addressing mode must be one of {list(MAX_ADDRESS)}, got {mode!r}")
    if not 1 <= address <= MAX_ADDRESS[mode]:
        raise ValueError(f"FBB address {address} out of range 1..{MAX_ADDRESS[mode]} ({mode} addressing)")
    if mode == "super-expanded":
        return bytes([SUPER_EXPANDED_PREFIX, address])
    return bytes([0xF0 + address if address < 16 else 0xE0 + address - 16])


def for_bird(address: int | None, cmd: bytes, mode: str = "normal") -> bytes:
    """``cmd`` prefixed for ``address``; ``None`` or 0 sends it to the unit on the port."""
    return cmd if not address else to_fbb(address, mode) + cmd


def point() -> bytes:
    return command("POINT")


def stream() -> bytes:
    return command("STREAM")


def stream_stop() -> bytes:
    return command("STREAM STOP")


def run() -> bytes:
    return command("RUN")


def sleep() -> bytes:
    return command("SLEEP")


def set_format(fmt: Format) -> bytes:
    return bytes([FORMAT_COMMAND[Format(fmt)]])


def hemisphere(name: str) -> bytes:
    if name not in HEMISPHERES:
        raise ValueError(f"hemisphere must be one of {list(HEMISPHERES)}, got {name!r}")
    return command("HEMISPHERE", HEMISPHERES[name])


def report_rate(every: int) -> bytes:
    if every not in REPORT_RATE_COMMAND:
        raise ValueError(f"report rate must be one of {list(REPORT_RATE_COMMAND)}, got {every!r}")
    return bytes([REPORT_RATE_COMMAND[every]])


def examine(param: int) -> bytes:
    return command("EXAMINE VALUE", bytes([param]))


def change(param: int, data: bytes) -> bytes:
    """CHANGE VALUE with the parameter's exact data length (checked)."""
    p = PARAMETERS.get(param)
    if p is None or p.change_len is None:
        raise ValueError(f"parameter {param} cannot be changed")
    if len(data) != p.change_len:
        raise ValueError(f"CHANGE {p.name} takes {p.change_len} data bytes, got {len(data)}")
    return bytes([0x50, param]) + bytes(data)


def auto_config(n_units: int) -> bytes:
    """FBB AUTO-CONFIGURATION for ``n_units`` units, the ERC included."""
    if not 1 <= n_units <= 126:
        raise ValueError(f"auto-config needs 1..126 units, got {n_units}")
    return change(50, bytes([n_units]))


def group_mode(on: bool) -> bytes:
    return change(35, bytes([int(on)]))


def next_transmitter(address: int, transmitter: int = 0) -> bytes:
    if not (0 <= address <= 15 and 0 <= transmitter <= 3):
        raise ValueError(f"NEXT TRANSMITTER needs address 0..15 and transmitter 0..3, got {address}, {transmitter}")
    return command("NEXT TRANSMITTER", bytes([(address << 4) | transmitter]))
