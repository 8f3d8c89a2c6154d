"""The emulated flock's hardware: which units sit at which FBB address, and their settings.

A standalone bird is one unit at address 0 (model ``6DFOB``) with its own transmitter. A
flock without ERT has birds at 1..n, the master (1) driving the transmitter. With the
Extended Range Transmitter the ERC (``6DERC``, no sensor) is the master at address 1 and
the birds are at 2..n+1 (AUTO-CONFIG counts the ERC).
"""
from __future__ import annotations

from dataclasses import dataclass, field

from arreg.tracking.fob.commands import MAX_ADDRESS
from arreg.tracking.fob.records import Format


@dataclass
class Unit:
    """One FBB unit and the settings the host can change on it."""

    address: int
    model_id: str
    has_sensor: bool
    transmitter: bool
    ert: bool = False
    format: Format = Format.POSITION_ANGLES
    hemisphere: bytes = b"\x00\x00"  # forward, the power-up default
    button_mode: int = 0
    metal: bool = False  # METAL on: a metal byte after each record
    position_scaling: int = 0  # 0: 36 in, 1: 72 in (ignored with the ERT)
    stored: dict[str, bytes] = field(default_factory=dict)  # accepted but not modelled (ALIGN, OFFSET ...)

    def reset_settings(self) -> None:
        self.format = Format.POSITION_ANGLES
        self.hemisphere = b"\x00\x00"
        self.button_mode = 0
        self.metal = False
        self.position_scaling = 0
        self.stored.clear()


@dataclass(frozen=True)
class EmulatorConfig:
    """What hardware is emulated.

    birds : sensors (receivers).
    ert : an Extended Range Transmitter behind an ERC at address 1.
    standalone : one bird at address 0; default ``birds == 1 and not ert``.
    addressing : FBB addressing mode (DIP switch): normal, expanded, super-expanded.
    baud : model the byte time on the wire (10 bits per byte); None: no delay.
    crystal_mhz, revision : reported by EXAMINE 2 and 1.
    """

    birds: int = 1
    ert: bool = False
    standalone: bool | None = None
    addressing: str = "normal"
    baud: int | None = None
    crystal_mhz: int = 25
    revision: tuple[int, int] = (3, 67)

    def __post_init__(self) -> None:
        if self.addressing not in MAX_ADDRESS:
            raise ValueError(f"addressing must be one of {list(MAX_ADDRESS)}, got {self.addressing!r}")
        if self.is_standalone and (self.birds != 1 or self.ert):
            raise ValueError("a standalone unit has exactly one bird and no ERT")
        n_units = self.birds + int(self.ert)
        if not 1 <= self.birds or n_units > MAX_ADDRESS[self.addressing]:
            raise ValueError(f"{n_units} units do not fit {self.addressing} addressing "
                             f"(1..{MAX_ADDRESS[self.addressing]})")

    @property
    def is_standalone(self) -> bool:
        return self.standalone if self.standalone is not None else (self.birds == 1 and not self.ert)

    def build_units(self) -> dict[int, Unit]:
        if self.is_standalone:
            return {0: Unit(0, "6DFOB", has_sensor=True, transmitter=True)}
        units = {}
        if self.ert:
            units[1] = Unit(1, "6DERC", has_sensor=False, transmitter=True, ert=True)
        first = 1 + int(self.ert)
        for i in range(self.birds):
            a = first + i
            units[a] = Unit(a, "6DFOB", has_sensor=True, transmitter=(a == 1))
        return units
