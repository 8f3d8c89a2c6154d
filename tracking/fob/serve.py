"""A simulated-lab Flock of Birds served on a pseudo-terminal: what ``arreg emulate fob`` runs.

:func:`serve_fob` builds the emulator (units, faults, the lab that measures the trajectory's
true poses) and serves it on a :class:`~arreg.tracking.fob.pty_link.PtyLink` until ``stop`` is
set; a host opens the link as it would open ``/dev/ttyUSB0``.
"""
from __future__ import annotations

import os
import threading
from dataclasses import asdict, dataclass
from typing import Callable, Sequence

import numpy as np

from arreg.calib.errors import InputError
from arreg.tracking.fob.emulator import FobEmulator
from arreg.tracking.fob.faults import Faults
from arreg.tracking.fob.pose_sources import TrajectorySource, load_lab
from arreg.tracking.fob.pty_link import PtyLink
from arreg.tracking.fob.trajectory import load_trajectory
from arreg.tracking.fob.units import EmulatorConfig


@dataclass(frozen=True)
class LinkSummary:
    """What went over the link while it was served."""

    link: str
    slave_name: str
    bytes_in: int
    bytes_out: int
    bytes_dropped: int
    garbage_bytes: int  # inserted by the garbage fault
    vanished: int  # times the port went away

    def to_json(self) -> dict:
        return asdict(self)


def serve_fob(link: str | os.PathLike, stop: threading.Event, *, lab: str = "unc-lab", trajectory: str = "head",
              birds: int = 1, ert: bool = True, baud: int | None = 115200, addressing: str = "normal",
              seed: int = 0, drop: float = 0.0, corrupt: float = 0.0, garbage_rate_hz: float = 0.0,
              stalls: Sequence[tuple[float, float]] = (), vanishings: Sequence[tuple[float, float]] = (),
              on_ready: Callable[[PtyLink, FobEmulator], None] | None = None) -> LinkSummary:
    """Serve an emulated flock on a pty symlinked at ``link`` until ``stop`` is set.

    Parameters
    ----------
    lab : lab TOML or name under ``assets/labs``, or ``ideal`` (no distortion).
    trajectory : ``head``, ``still`` or a trajectory CSV of true receiver poses.
    birds, ert, addressing : the flock (sensors, an Extended Range Transmitter behind an ERC at
        address 1, the FBB addressing mode).
    baud : the byte time modelled; None: none.
    seed : noise seed.
    drop, corrupt : probability of dropping / flipping a bit of each output byte.
    garbage_rate_hz : bursts of 1-32 random bytes per second inserted in the output.
    stalls : ``(start_s, duration_s)`` windows of device time in which nothing is sent.
    vanishings : ``(at_s, duration_s)``: the port disappears, then a new one appears at ``link``.
    on_ready : called once the link is up, before serving.

    Bad settings, an unloadable lab or trajectory, or a link that cannot be made are an
    :class:`InputError`; the link is removed when serving ends.
    """
    try:
        config = EmulatorConfig(birds=birds, ert=ert, baud=baud or None, addressing=addressing)
        faults = Faults(drop_prob=drop, corrupt_prob=corrupt, seed=seed, garbage_rate_hz=garbage_rate_hz)
    except ValueError as exc:
        raise InputError(None, "options", str(exc)) from None
    for start, duration in stalls:
        faults.stall(start, duration)
    try:
        lab_model = load_lab(lab)
    except (OSError, ImportError) as exc:
        raise InputError(lab, None, f"cannot load the simulated lab ({exc})") from None
    source = TrajectorySource(load_trajectory(trajectory), lab_model, np.random.default_rng(seed))
    emulator = FobEmulator(source, config, faults)
    try:
        pty = PtyLink(emulator, link)
    except (OSError, FileExistsError) as exc:
        raise InputError(link, None, f"cannot create the link ({exc})") from None
    for at, duration in vanishings:
        pty.vanish(at, duration)
    with pty:
        if on_ready is not None:
            on_ready(pty, emulator)
        pty.serve(stop)
    return LinkSummary(str(link), pty.slave_name, pty.bytes_in, pty.bytes_out, pty.bytes_dropped,
                       emulator.faults.garbage_bytes, pty.vanished_count)
