"""Find out what is on the port before configuring it: standalone bird or flock, ERT or not.

:func:`detect` asks the unit on the RS-232 port (before AUTO-CONFIG, so only EXAMINE):

* FBB ADDRESS (EXAMINE 21): 0 is a standalone unit (fact sheet: "FBB address 0 =
  standalone unit");
* FBB ADDRESSING MODE (19), so that FLOCK SYSTEM STATUS is read at its length;
* SYSTEM MODEL IDENTIFICATION (15): ``6DERC`` is the Extended Range Controller, i.e. an
  ERT system (the fact sheet: there is no "6DERT");
* FLOCK SYSTEM STATUS (36): the accessible units with a sensor are the birds, a unit whose
  "transmitter is ERT" bit is set also marks an ERT system. FreeVR's Flock driver
  likewise sets itself up from this status ("use status info to determine setup").

:meth:`FobDriver.wait_until_running` measures the wait after AUTO-CONFIG instead of VRPN's
fixed 10 s (what ``initialize()`` does unless given a fixed wait): after the manual's
minimum of 600 ms it polls FLOCK SYSTEM STATUS until every expected unit is accessible and
running, within the hardware's bound (10 s). The emulator reports running at the first
poll, so the wait is the manual's minimum there; a real flock takes what it takes.

:func:`open_detected` puts both together: explicit settings win, the rest is detected,
and the returned :class:`~arreg.tracking.fob.driver.FobDriver` is initialised.
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass

from arreg.tracking.fob import commands as cmd
from arreg.tracking.fob import examine as ex
from arreg.tracking.fob.driver import FobConfig, FobDriver, open_port

log = logging.getLogger(__name__)

ADDRESSING_OF_CODE = {v: k for k, v in cmd.ADDRESSING_MODES.items()}


@dataclass(frozen=True)
class FlockLayout:
    """What :func:`detect` found. ``units`` are the accessible FBB units (empty standalone)."""

    standalone: bool
    ert: bool
    birds: int
    addressing: str
    master_model: str
    units: tuple[ex.UnitStatus, ...] = ()

    @property
    def sensor_addresses(self) -> list[int]:
        return [u.address for u in self.units if u.has_sensor]


def _clock(port):
    return getattr(port, "monotonic", time.monotonic), getattr(port, "sleep", time.sleep)


def _probe(port, addressing: str = "normal") -> FobDriver:
    # a driver used only for EXAMINE (its config is never sent to the device)
    return FobDriver(port, FobConfig(addressing=addressing, rts_reset=False))


def detect(port) -> FlockLayout:
    """Examine the unit on an open ``port`` (serial-like object) and its flock.

    Stops any stream first. Raises :class:`FobError` when the unit does not answer.
    """
    _, sleep = _clock(port)
    probe = _probe(port)
    probe.send(cmd.stream_stop())
    sleep(0.05)
    port.reset_input_buffer()
    address = probe.examine(21)[0]
    model = ex.decode_model_id(probe.examine(15))
    if address == 0:
        return FlockLayout(standalone=True, ert=False, birds=1, addressing="normal", master_model=model)
    addressing = ADDRESSING_OF_CODE.get(probe.examine(19)[0], "normal")
    units = tuple(u for u in ex.decode_flock_status(_probe(port, addressing).examine(36)) if u.accessible)
    ert = model.upper().startswith("6DERC") or any(u.ert for u in units)
    birds = sum(u.has_sensor for u in units)
    if not birds:
        log.warning("Flock of Birds: the flock status lists no sensor before AUTO-CONFIG; assuming 1 bird")
    return FlockLayout(standalone=False, ert=ert, birds=max(birds, 1), addressing=addressing,
                       master_model=model, units=units)


def open_detected(port, birds: int | None = None, ert: bool | None = None,
                  autoconfig_wait: float | None = None, **settings) -> FobDriver:
    """An initialised :class:`FobDriver` on ``port`` (path, URL or open port object).

    ``birds`` and ``ert`` are detected when None; ``autoconfig_wait`` (seconds) None is
    measured by the driver's ``initialize()`` (:meth:`FobDriver.wait_until_running`);
    ``settings`` are further :class:`FobConfig` fields (format, hemisphere, baud ...).
    On any failure the port is closed (also one passed in open) and the error re-raised.
    """
    raw = open_port(port, settings.get("baud", 115200)) if isinstance(port, str) else port
    try:
        found = detect(raw)
        standalone = found.standalone and not ert and (birds or 1) == 1
        config = FobConfig(birds=birds or found.birds, ert=found.ert if ert is None else ert,
                           standalone=standalone, addressing=found.addressing,
                           autoconfig_wait_after_s=autoconfig_wait, **settings)
        if not standalone:
            missing = sorted(set(config.addresses) - set(found.sensor_addresses))
            if found.units and missing:
                log.warning("Flock of Birds: no sensor found at address(es) %s", missing)
        log.info("Flock of Birds: %s", found)
        driver = FobDriver(raw, config)
        driver.initialize()
    except BaseException:
        raw.close()
        raise
    return driver
