"""Opening a collection session: the FOB port, the truth tracker, the operator, the journal meta.

``--port sim://[LAB]`` is the in-process emulator driven by the simulated operator (the
readings still travel as protocol bytes through :class:`arreg.tracking.fob.driver.FobDriver`);
any other port is a real device (or a pty emulator) read by the driver, with the truth
replayed from a log since no real arm driver exists yet — on the schedule of a plan the
emulator replays (:mod:`arreg.app.collection.replay_plan`), or sample by sample from the log.
"""
from __future__ import annotations

import platform
from dataclasses import asdict, dataclass
from pathlib import Path
from urllib.parse import urlparse

import numpy as np

from arreg.calib.auxiliary import AuxiliaryTransforms
from arreg.calib.errors import InputError
from arreg.calib.provenance import file_sha256
from arreg.calib.readings_csv import read_readings
from arreg.app.collection.collector import CutOffs, Operator
from arreg.app.collection.replay_plan import ReplayOperator, ReplayPlan, ScheduledOperator, link_clock_origin
from arreg.app.collection.sim_placement import OrientationPlan, QueuedPoseSource, SimOperator
from arreg.tracking.fob.driver import FobConfig, FobDriver
from arreg.tracking.fob.emulator import FobEmulator
from arreg.tracking.fob.transport import InProcessSerial
from arreg.tracking.fob.units import EmulatorConfig
from arreg.tracking.resources import lab_path
from arreg.tracking.truth import ReplayTruth, SimFaroTruth, TruthTracker


@dataclass
class Session:
    fob: FobDriver
    truth: TruthTracker
    operator: Operator
    meta: dict
    period_s: float = 0.0  # the FOB's measurement period: readings of a sample are this far apart

    def close(self) -> None:
        self.fob.close()


def sim_lab_name(port: str, lab: str | None) -> str:
    """The lab of a ``sim://`` port: the URL's (``sim://unc-lab``) or ``--lab``; they must agree."""
    parsed = urlparse(port)
    if parsed.query:
        raise InputError(port, None, "collection drives the in-process emulator itself: "
                                     "give the lab only, sim://LAB (no ?options)")
    url_lab = (parsed.netloc + parsed.path) or None
    if url_lab and lab and url_lab != lab:
        raise InputError(port, None, f"port's lab {url_lab!r} differs from --lab {lab!r}")
    name = url_lab or lab
    if not name:
        raise InputError(port, None, "no lab: pass --lab NAME or --port sim://NAME")
    return name


def _lab_meta(name: str) -> dict:
    path = lab_path(name)
    try:
        digest = file_sha256(path)
    except OSError as exc:
        raise InputError(path, None, f"cannot read lab: {exc.strerror}") from None
    from arreg.tracking.sim.lab import Lab  # only when simulating
    return {"lab": name, "lab_path": str(path), "lab_sha256": digest,
            "receiver_serial": Lab.from_toml(path).receiver_serial}


def open_session(port: str, lab: str | None, seed: int, n_tracker: int, n_truth: int, total: int,
                 cutoffs: CutOffs, aux: AuxiliaryTransforms | None = None, truth_replay: str | None = None,
                 ert: bool = True, orientations: OrientationPlan | None = None,
                 replay: tuple[ReplayPlan, Path] | None = None, clock_origin_s: float | None = None,
                 autoconfig_wait_s: float | None = None) -> Session:
    """Open the devices for a session and describe it for the journal.

    ``orientations`` (simulated lab only) makes the operator hold the receiver at one position
    through a grid of orientations (paper §4.7) instead of collecting the lab's session.
    ``replay`` (a real port) is a plan (:mod:`arreg.app.collection.replay_plan`) and its folder that
    an emulator on the port replays: samples are read on its schedule, whose clock origin is
    ``clock_origin_s`` (default: when the port's link was created).
    """
    from arreg.tracking.sim.lab import Lab  # only when simulating

    meta: dict = {"port": port, "seed": int(seed), "samples": int(total), "tracker_readings": int(n_tracker),
                  "truth_readings": int(n_truth), "cutoffs": asdict(cutoffs),
                  "software": {"python": platform.python_version(), "numpy": np.__version__}}
    if port.startswith("sim://"):
        name = sim_lab_name(port, lab)
        meta.update(_lab_meta(name))
        lab_model = Lab.from_toml(lab_path(name))
        source = QueuedPoseSource(lab_model.measurement_rate_hz)
        # The simulated labs model the paper's Extended Range Transmitter (144-inch scale).
        serial_port = InProcessSerial(FobEmulator(source, EmulatorConfig(ert=True)), timeout=1.0, port=port)
        fob = FobDriver(serial_port, FobConfig(ert=True))
        truth = SimFaroTruth(lab_model.faro, aux, clock=serial_port.monotonic)
        if orientations is not None:
            orientations = orientations.at(lab_model)
            meta["orientations"] = orientations.as_meta()
        operator = SimOperator(lab_model, seed, n_tracker, n_truth, source, truth, total, orientations)
    else:
        if orientations is not None:
            raise InputError(port, None, "--orientations drives the simulated operator: use a sim:// port")
        if replay is not None:
            plan, folder = replay
            truth_replay = truth_replay or str(folder / plan.truth)
        if truth_replay is None:
            raise InputError(port, None, "a real FOB port needs a truth tracker: pass --truth-replay LOG.csv "
                                         "(no real arm driver yet)")
        if lab:
            meta.update(_lab_meta(lab))
        log = read_readings(truth_replay).of_source("truth")
        truth = ReplayTruth(log.position_m, log.quat_wxyz, aux=aux, name=str(truth_replay))
        fob = FobDriver(port, FobConfig(ert=ert, autoconfig_wait_after_s=autoconfig_wait_s))
        if replay is None:
            operator = ReplayOperator(truth, log.sample)
        else:
            origin = link_clock_origin(port) if clock_origin_s is None else clock_origin_s
            operator = ScheduledOperator(plan, truth, log.sample, origin)
            meta["plan"] = {**asdict(plan), "folder": str(Path(folder).resolve())}
    try:
        fob.initialize()
        meta["fob"] = {"config": {k: (v.name if hasattr(v, "name") else v) for k, v in asdict(fob.config).items()},
                       "info": fob.info().to_json()}
    except Exception:
        fob.close()
        raise
    meta["truth"] = truth.describe()
    meta["calibrations"] = {"auxiliary_transforms": meta["truth"].get("aux"), "correction": None}
    rates = [u["measurement_rate_hz"] for u in meta["fob"]["info"]["units"] if u["address"] in fob.config.addresses]
    return Session(fob, truth, operator, meta, 1.0 / min(rates) if rates and min(rates) > 0 else 0.0)
