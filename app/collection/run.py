"""One collection session from its settings to its summary: what ``arreg collect`` runs.

:func:`run_collection` resolves the session's settings (a resumed session keeps the
journal's, and refuses options that contradict them), the plan it follows (the §4.7
orientation grid, or a replay plan for a FOB on a serial port), checks that the journal can
take the whole session before any device is opened, opens the devices
(:func:`arreg.app.collection.session.open_session`), takes the samples not yet committed and
returns a :class:`CollectionSummary`. The demo and the tests call it directly; the command only
parses, calls and prints.
"""
from __future__ import annotations

import contextlib
import os
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from arreg.app.collection import session as devices
from arreg.app.collection.collector import CutOffs, Progress, collect, remaining
from arreg.app.collection.journal import Journal
from arreg.app.collection.replay_plan import ReplayPlan, load_plan
from arreg.app.collection.sim_placement import OrientationPlan
from arreg.app.progress import progress
from arreg.calib.auxiliary import AuxiliaryTransforms
from arreg.calib.errors import InputError
from arreg.calib.importers.auxiliary_json import load_auxiliary, parse_auxiliary

# Settings a resumed session must keep (the journal's values are used when they are omitted).
SESSION_KEYS = ("lab", "port", "seed", "tracker_readings", "truth_readings")
DEFAULTS = {"port": "sim://", "seed": 0, "tracker_readings": 11, "truth_readings": 3}
# What a replay plan sets for a new session when it is not given.
PLAN_KEYS = ("lab", "seed", "samples", "tracker_readings", "truth_readings")


@dataclass(frozen=True)
class CollectionSummary:
    """What a collection run left in its journal, and how this run went."""

    journal: str
    samples_planned: int
    committed: int
    kept: int
    rejected: int
    taken_this_run: int
    unplaceable: int
    rate_samples_per_s: float
    seed: int
    lab: str  # the lab's name, or the port for a device without one

    def to_json(self) -> dict:
        return asdict(self)

    def line(self) -> str:
        """The one-line summary ``arreg collect`` prints."""
        return (f"{self.committed} of {self.samples_planned} samples committed to {self.journal} "
                f"({self.kept} kept, {self.rejected} rejected by the noise cut-offs; {self.taken_this_run} this run at "
                f"{self.rate_samples_per_s:.1f}/s" + (f"; {self.unplaceable} unplaceable" if self.unplaceable else "")
                + ")")


def run_collection(journal: str | os.PathLike, samples: int | None = None, *, resume: bool = False,
                   lab: str | None = None, port: str | None = None, seed: int | None = None,
                   tracker_readings: int | None = None, truth_readings: int | None = None,
                   aux: str | os.PathLike | None = None, truth_replay: str | os.PathLike | None = None,
                   orientations: OrientationPlan | None = None, plan: str | os.PathLike | None = None,
                   clock_origin_s: float | None = None, autoconfig_wait_s: float | None = None,
                   show_progress: bool = False, on_start: Callable[[int], None] | None = None,
                   on_sample: Callable[[Progress], None] | None = None, truth: str | None = None,
                   freehand=None, on_station=None):
    """Take the samples of a session that ``journal`` does not hold yet; see the module docstring.

    Parameters
    ----------
    journal : the SQLite journal; new unless ``resume``.
    samples : samples in the session (default: a resumed session's, a plan's, the whole grid).
    lab, port, seed, tracker_readings, truth_readings : the session's settings; None takes the
        resumed session's, then a replay plan's, then the defaults (``sim://``, seed 0, 11 and 3
        readings per sample).
    aux : auxiliary transforms JSON closing the truth readings (default: the simulator's truth;
        a resumed session keeps its own).
    truth_replay : interchange CSV whose truth rows replay a truth tracker (a real FOB port).
    orientations : the §4.7 fixed-position grid (simulated lab; a resumed session keeps its own).
    plan : ``plan.json`` of :func:`arreg.app.collection.replay_plan.write_plan` that an emulator
        on ``port`` replays, with ``clock_origin_s`` its clock origin (default: the link's creation).
    autoconfig_wait_s : fixed wait after AUTO-CONFIG (default: poll the flock status).
    show_progress : draw a progress bar on stderr.
    on_start, on_sample : called with sample ``k`` when it is about to be read, and with the
        running counts after each commit.
    truth, freehand, on_station : a streaming port (``igtl://``) pairs with the ``truth`` stream
        and collects freehand stations instead (:func:`arreg.app.collection.freehand.run_freehand`
        with :class:`~arreg.app.collection.freehand.FreehandOptions` ``freehand``), returning its
        :class:`~arreg.app.collection.freehand.FreehandSummary`.
    """
    stored = None
    if resume:
        with Journal.open(journal, writable=False) as j:
            stored = j.meta()
    if _is_stream(port) or truth is not None or (stored is not None and "freehand" in stored):
        return _freehand(journal, samples, resume, port, truth, freehand, aux, show_progress, on_station,
                         lab=lab, seed=seed, orientations=orientations, plan=plan, truth_replay=truth_replay)
    given = {"lab": lab, "port": port, "seed": seed, "tracker_readings": tracker_readings,
             "truth_readings": truth_readings, "samples": samples}
    replay = _replay_plan(plan, stored)
    if replay is not None and stored is None:  # a new session takes the plan's settings it is not given
        given = {k: getattr(replay[0], k) if v is None and k in PLAN_KEYS else v for k, v in given.items()}
    s = _settings(journal, given, stored)
    grid = _orientation_plan(journal, orientations, stored)
    samples = given["samples"]
    total = samples if samples is not None else (stored or {}).get("samples")
    if grid is not None:  # the grid's first `samples` orientations (all by default)
        if total is not None and total > len(grid):
            raise InputError(None, "--samples", f"the orientation grid has {len(grid)} samples, fewer than {total}")
        total = len(grid) if samples is None else total
    if total is None or total < 1:
        raise InputError(None, "--samples", "required: how many samples the session takes (>= 1)")
    transforms = _auxiliary(journal, aux, stored)

    with contextlib.ExitStack() as stack:
        # The journal must be able to take the whole session before any device is touched.
        if resume:
            j = stack.enter_context(Journal.open(journal, planned_samples=total))
        else:
            Journal.check_new(journal, total)
        session = devices.open_session(s["port"], s.get("lab"), s["seed"], s["tracker_readings"],
                                       s["truth_readings"], total, CutOffs(), transforms, truth_replay,
                                       orientations=grid, replay=replay, clock_origin_s=clock_origin_s,
                                       autoconfig_wait_s=autoconfig_wait_s)
        stack.callback(session.close)
        if resume:
            j.set_meta("samples", total)
            j.set_meta("resumed", stored.get("resumed", 0) + 1)
        else:
            j = stack.enter_context(Journal.create(journal, session.meta, planned_samples=total))
        todo = session.operator.order(remaining(j, total))  # a scheduled operator starts where its schedule is
        with progress(disable=not show_progress) as bar:
            task = bar.add_task("collect", total=total, completed=total - len(todo), status="", unit="samples")

            def committed(state: Progress) -> None:
                bar.update(task, advance=1, status=state.status())
                if on_sample is not None:
                    on_sample(state)

            state = collect(j, session.fob, session.truth, todo, s["tracker_readings"], s["truth_readings"],
                            session.operator, on_sample=committed, period_s=session.period_s, on_start=on_start)
        n_committed = len(j.committed())
        kept, rejected = j.counts()
    return CollectionSummary(str(journal), total, n_committed, kept, rejected, state.done_this_run, state.skipped,
                             round(state.rate(), 2), s["seed"], s.get("lab") or s["port"])


def _is_stream(port: str | None) -> bool:
    """A port streaming poses on its own (OpenIGTLink), rather than a FOB polled sample by sample."""
    return port is not None and port.startswith("igtl://")


def _freehand(journal, samples, resume, port, truth, options, aux, show_progress, on_station, **fob_only):
    """The freehand path (:mod:`arreg.app.collection.freehand`); refuses the FOB session's options."""
    from arreg.app.collection.freehand import FreehandOptions, run_freehand

    given = [k for k, v in fob_only.items() if v is not None]
    if given:
        raise InputError(None, f"--{given[0].replace('_', '-')}", "does not apply to a freehand collection "
                                                                  "(--port igtl://... --truth igtl://...)")
    if not resume and not _is_stream(port):
        raise InputError(port, None, "--truth pairs with a streaming tracker: --port igtl://HOST:PORT/DEVICE")
    return run_freehand(journal, samples, port, truth, resume=resume, options=options or FreehandOptions(),
                        aux=aux, show_progress=show_progress, on_station=on_station)


def _settings(journal, given: dict, stored: dict | None) -> dict:
    """The session's settings: the given ones, a resumed session's for those omitted, then defaults."""
    given = {k: given[k] for k in SESSION_KEYS if given[k] is not None}
    if stored is None:
        return {**DEFAULTS, **given}
    for k, v in given.items():
        if k in stored and stored[k] != v:
            raise InputError(journal, f"meta {k}", f"--resume with {k}={v!r} but the session has {stored[k]!r}")
    return {**DEFAULTS, **{k: stored[k] for k in SESSION_KEYS if k in stored}, **given}


def _orientation_plan(journal, orientations: OrientationPlan | None, stored: dict | None) -> OrientationPlan | None:
    """The §4.7 plan (a resumed session keeps its own), or None."""
    if stored is not None and "orientations" in stored:
        return OrientationPlan.from_meta(stored["orientations"])
    if stored is not None and orientations is not None:
        raise InputError(journal, "meta orientations", "--resume --orientations, but the session is not one")
    return orientations


def _replay_plan(path, stored: dict | None) -> tuple[ReplayPlan, Path] | None:
    """The replay plan and its folder (a resumed session keeps its own), or None."""
    if path is None and stored is not None and "plan" in stored:
        path = Path(stored["plan"]["folder"]) / "plan.json"
    return None if path is None else load_plan(path)


def _auxiliary(journal, path, stored: dict | None) -> AuxiliaryTransforms | None:
    """The auxiliary transforms of ``path``; a resumed session closes its truth readings with
    the loop it started with, and refuses others."""
    aux = load_auxiliary(path) if path else None
    if stored is None:
        return aux
    used = parse_auxiliary(stored.get("truth", {}).get("aux"), f"{journal} meta truth.aux")
    if aux is not None and (not np.allclose(aux.receiver2tip.as_matrix(), used.receiver2tip.as_matrix())
                            or not np.allclose(aux.base2transmitter.as_matrix(), used.base2transmitter.as_matrix())):
        raise InputError(path, None, "--resume with other auxiliary transforms than the session's")
    return used
