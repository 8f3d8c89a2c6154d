"""In-process transport: a pyserial-``Serial`` look-alike wired straight to an emulator.

No pty and no real waiting: a simulated clock advances only when the host reads (up to
the moment the requested bytes exist, or by the read timeout) or sleeps through
:meth:`InProcessSerial.sleep`. The driver picks up :meth:`monotonic` and :meth:`sleep`
from the port when they exist, so its code path is the one used on real ports while a
long collection runs far faster than real time.

``sim://`` URLs (accepted by the driver and every ``--port`` option)::

    sim://LAB?birds=N&ert=0|1&trajectory=NAME|FILE&seed=S&baud=B

(defaults: 1 bird, no ERT, ``head``, seed 0, 115200 baud, whose byte time the simulated
clock honours; ``baud=0`` turns it off). ``LAB`` is ``ideal`` (no distortion, no noise) or a lab name/TOML for ``arreg.tracking.sim``
(``unc-lab``); ``trajectory`` defaults to ``head`` (``still`` for a fixed pose, or
``pushed`` for a :class:`~arreg.tracking.fob.pose_sources.PushedPoseSource` the caller drives
through ``port.emulator.source.push``).
"""
from __future__ import annotations

from urllib.parse import parse_qs, urlparse

import numpy as np

from arreg.calib.errors import InputError
from arreg.tracking.fob.emulator import FobEmulator
from arreg.tracking.fob.pose_sources import PushedPoseSource, TrajectorySource, load_lab
from arreg.tracking.fob.trajectory import load_trajectory
from arreg.tracking.fob.units import EmulatorConfig


class SimClock:
    def __init__(self, t_s: float = 0.0):
        self.t_s = t_s

    def __call__(self) -> float:
        return self.t_s


class InProcessSerial:
    """Enough of ``serial.Serial`` for the driver: read/write/in_waiting/timeout/...

    ``rts`` high then low power-cycles the emulated device, like the real reset line.
    """

    def __init__(self, emulator: FobEmulator, timeout: float | None = 1.0, port: str = "sim://"):
        self.emulator = emulator
        self.clock = SimClock()
        self.timeout = timeout
        self.port = port
        self.baudrate = emulator.config.baud or 115200
        self.is_open = True
        self._rx = bytearray()
        self._rts = False
        self.dtr = False

    # --- time ---------------------------------------------------------------------------

    def monotonic(self) -> float:
        return self.clock.t_s

    def sleep(self, seconds: float) -> None:
        self.clock.t_s += max(0.0, seconds)

    # --- pyserial surface ---------------------------------------------------------------

    @property
    def rts(self) -> bool:
        return self._rts

    @rts.setter
    def rts(self, value: bool) -> None:
        if self._rts and not value:
            self.emulator.power_on(self.clock.t_s)
        self._rts = bool(value)

    def _check_open(self) -> None:
        if not self.is_open:
            raise OSError("port is closed")

    def _collect(self) -> None:
        self._rx += self.emulator.output_until(self.clock.t_s)

    @property
    def in_waiting(self) -> int:
        self._check_open()
        self._collect()
        return len(self._rx)

    def read(self, size: int = 1) -> bytes:
        """Up to ``size`` bytes; advances the clock until they exist or the timeout passes."""
        self._check_open()
        deadline = self.clock.t_s + (self.timeout if self.timeout is not None else float("inf"))
        self._collect()
        while len(self._rx) < size:
            t_next = self.emulator.next_output_time()
            if t_next is None or t_next > deadline:
                if deadline != float("inf"):
                    self.clock.t_s = max(self.clock.t_s, deadline)
                self._collect()
                break
            self.clock.t_s = max(self.clock.t_s, t_next)
            self._collect()
        out = bytes(self._rx[:size])
        del self._rx[:size]
        return out

    def write(self, data: bytes) -> int:
        self._check_open()
        self.emulator.receive(bytes(data), self.clock.t_s)
        return len(data)

    def flush(self) -> None:
        pass

    def reset_input_buffer(self) -> None:
        self._collect()
        self._rx.clear()

    def reset_output_buffer(self) -> None:
        pass

    def close(self) -> None:
        self.is_open = False

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def open_sim_url(url: str, timeout: float | None = 1.0) -> InProcessSerial:
    """An :class:`InProcessSerial` from a ``sim://`` URL (see the module docstring)."""
    parsed = urlparse(url)
    if parsed.scheme != "sim":
        raise InputError(url, None, "not a sim:// URL")
    query = {k: v[-1] for k, v in parse_qs(parsed.query).items()}
    unknown = set(query) - {"birds", "ert", "trajectory", "seed", "baud"}
    if unknown:
        raise InputError(url, None, f"unknown sim:// option(s): {', '.join(sorted(unknown))}")
    try:
        birds = int(query.get("birds", 1))
        ert = query.get("ert", "0") in ("1", "true", "yes")
        seed = int(query.get("seed", 0))
        baud = int(query.get("baud", 115200))  # byte time on the simulated wire; 0: none
        config = EmulatorConfig(birds=birds, ert=ert, baud=baud or None)
    except ValueError as exc:
        raise InputError(url, None, f"bad sim:// option: {exc}") from None
    lab = load_lab(parsed.netloc + parsed.path or "ideal")
    rng = np.random.default_rng(seed)
    name = query.get("trajectory", "head")
    source = PushedPoseSource(lab, rng) if name == "pushed" else TrajectorySource(load_trajectory(name), lab, rng)
    return InProcessSerial(FobEmulator(source, config), timeout=timeout, port=url)


def sim_url_options(url: str) -> dict:
    """``birds`` and ``ert`` of a ``sim://`` URL (the defaults a driver should match)."""
    query = {k: v[-1] for k, v in parse_qs(urlparse(url).query).items()}
    return {"birds": int(query.get("birds", 1)), "ert": query.get("ert", "0") in ("1", "true", "yes")}
