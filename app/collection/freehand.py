"""Freehand collection from two streaming trackers: stations taken when both streams hold still.

``arreg collect --port igtl://…/EMSensorToTracker --truth igtl://…/MarkerToTracker``: an EM
sensor and an optical marker on one rigid body, carried by hand between stations. Both streams
are read concurrently (one thread per :class:`arreg.tracking.tracker_port.Tracker`); after a
warm-up the offset between their clocks is estimated from the motion
(:func:`arreg.calib.clock_offset.estimate_clock_offset`, refreshed every ``refresh_s``) and
removed; when both streams have been still for ``still_s`` (:mod:`arreg.calib.stillness`) the
station is taken: ``tracker_readings`` EM readings spread over the still window and
``truth_readings`` truth readings interpolated to EM instants inside it
(:func:`arreg.calib.time_pairing.pair_by_time`, a pair more than ``max_skew_s`` from a truth
reading rejected), scored with the paper's noise cut-offs exactly as
:func:`arreg.app.collection.collector.take_sample` does, and committed to the same journal.
The body must move again before the next station.

Journal rows: ``tracker`` the EM readings (``receiver2transmitter``), ``truth_raw`` the truth
device's own pose (``marker2tracker``: the marker plays the Faro tip, the optical tracker the
Faro base), ``truth`` those closed into the transmitter frame through ``aux`` (identity until
``arreg loop calibrate`` has estimated the loop). Time columns are host times (``t_host_s``) of
the EM readings; a truth row carries the time of the EM reading it was interpolated to.
"""
from __future__ import annotations

import contextlib
import os
import threading
import time
from dataclasses import asdict, dataclass, field
from typing import Callable

import numpy as np

from arreg.app.collection.collector import CutOffs
from arreg.app.collection.journal import Journal, SampleRecord
from arreg.app.progress import progress
from arreg.calib.auxiliary import AuxiliaryTransforms
from arreg.calib.clock_offset import ClockOffset, estimate_clock_offset
from arreg.calib.errors import InputError
from arreg.calib.importers.auxiliary_json import aux_to_json, load_auxiliary, parse_auxiliary
from arreg.calib.metrics import orientation_noise, position_noise_m
from arreg.calib.stillness import Thresholds, still_mask, still_windows
from arreg.calib.time_pairing import DEFAULT_MAX_SKEW_S, pair_by_time
from arreg.tracking.readings import TrackerReadings
from arreg.tracking.tracker_port import TrackerError

OFFSET_WINDOW_S = 40.0  # the most recent stretch of motion the clock offset is estimated from
RECENT_S = 4.0  # the stretch searched for a still window
NO_DATA_TIMEOUT_S = 10.0


@dataclass(frozen=True)
class FreehandOptions:
    """How stations are found and taken (seconds, SI units)."""

    tracker_readings: int = 11
    truth_readings: int = 3
    max_skew_s: float = DEFAULT_MAX_SKEW_S
    still_s: float = 0.5
    warmup_s: float = 8.0
    refresh_s: float = 10.0
    max_offset_s: float = 0.25
    thresholds: Thresholds = field(default_factory=Thresholds)

    def __post_init__(self) -> None:
        if self.tracker_readings < 2 or self.truth_readings < 1:
            raise InputError(None, "--tracker-readings/--truth-readings", "need >= 2 tracker and >= 1 truth readings")
        if self.max_skew_s <= 0:
            raise InputError(None, "--max-skew", f"must be positive, got {self.max_skew_s}")
        if self.still_s <= 0 or self.warmup_s <= 0:
            raise InputError(None, "--still/--warmup", "must be positive")


@dataclass(frozen=True)
class Station:
    """What :func:`run_freehand` tells its caller after each committed station."""

    k: int
    kept: bool
    skew_rejected: int
    offset_s: float
    noise: tuple[float, float, float, float]

    def line(self) -> str:
        return (f"station {self.k} taken ({'kept' if self.kept else 'rejected'}) · "
                f"{self.skew_rejected} pairs rejected for skew")


@dataclass(frozen=True)
class FreehandSummary:
    journal: str
    samples_planned: int
    committed: int
    kept: int
    rejected: int
    taken_this_run: int
    skew_rejected: int
    stations_skipped: int  # still windows without enough readings or pairs
    clock_offset_s: float | None
    clock_offset_correlation: float | None
    rate_samples_per_s: float
    port: str
    truth: str

    def to_json(self) -> dict:
        return asdict(self)

    def line(self) -> str:
        offset = "n/a" if self.clock_offset_s is None else f"{1000 * self.clock_offset_s:+.1f} ms"
        return (f"{self.committed} of {self.samples_planned} stations committed to {self.journal} "
                f"({self.kept} kept, {self.rejected} rejected by the noise cut-offs; {self.taken_this_run} this run at "
                f"{self.rate_samples_per_s:.2f}/s; clock offset {offset}; {self.skew_rejected} pairs rejected for skew"
                + (f"; {self.stations_skipped} still windows skipped" if self.stations_skipped else "") + ")")


class _Stream:
    """One tracker read on its own thread into a growing buffer."""

    def __init__(self, tracker):
        self.tracker = tracker
        self._batches: list[TrackerReadings] = []
        self._lock = threading.Lock()
        self.error: BaseException | None = None
        self.last_arrival = time.monotonic()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        try:
            for batch in self.tracker.readings():
                with self._lock:
                    self._batches.append(batch)
                    self.last_arrival = time.monotonic()
        except BaseException as exc:  # handed to the main thread
            self.error = exc

    def snapshot(self, keep_s: float, use_sender: bool | None) -> TrackerReadings | None:
        """Every reading of the last ``keep_s`` seconds (older ones are dropped)."""
        with self._lock:
            if not self._batches:
                return None
            joined = TrackerReadings.concat(self._batches)
            t = _times(joined, bool(use_sender))
            joined = joined[t >= t[-1] - keep_s]
            self._batches = [joined]
        return joined

    def close(self) -> None:
        self.tracker.close()
        self._thread.join(timeout=2.0)


def _times(r: TrackerReadings, use_sender: bool) -> np.ndarray:
    return r.t_sender_s if use_sender and r.t_sender_s is not None else r.t_host_s


def _spread(n_have: int, n_want: int) -> np.ndarray:
    """``n_want`` indices spread evenly over ``0..n_have-1``."""
    return np.unique(np.round(np.linspace(0, n_have - 1, n_want)).astype(int))


def take_station(k: int, em: TrackerReadings, t_em: np.ndarray, truth: TrackerReadings, t_truth: np.ndarray,
                 window: tuple[float, float], options: FreehandOptions, aux: AuxiliaryTransforms,
                 cutoffs: CutOffs = CutOffs()) -> tuple[SampleRecord | None, int]:
    """Station ``k`` from the readings in ``window`` (EM clock; truth times already on it):
    the journal record (None when the window has too few readings or pairs) and the pairs
    rejected for skew or for lying outside the truth's span."""
    inside = np.flatnonzero((t_em >= window[0]) & (t_em <= window[1]))
    pairs = pair_by_time(t_em[inside], t_truth, truth.position_m, truth.quat_wxyz, options.max_skew_s)
    rejected = pairs.rejected_skew + pairs.rejected_outside
    if len(inside) < options.tracker_readings or len(pairs) < options.truth_readings:
        return None, rejected
    chosen = inside[_spread(len(inside), options.tracker_readings)]
    if len(chosen) < options.tracker_readings:
        return None, rejected
    picked = _spread(len(pairs), options.truth_readings)
    if len(picked) < options.truth_readings:
        return None, rejected
    t_pair = em.t_host_s[inside[pairs.index[picked]]]
    raw_p, raw_q = pairs.position_m[picked], pairs.quat_wxyz[picked]
    pos, quat = aux.receiver2transmitter_pq(raw_p, raw_q)
    tp, tq = em.position_m[chosen], em.quat_wxyz[chosen]
    noise = (float(position_noise_m(tp)), float(orientation_noise(tq)),
             float(position_noise_m(pos)), float(orientation_noise(quat)))

    def rows(t, p, q):
        return np.column_stack([t, p, q]).astype(float)

    return SampleRecord(k, rows(em.t_host_s[chosen], tp, tq), rows(t_pair, pos, quat), rows(t_pair, raw_p, raw_q),
                        cutoffs.keep(noise), noise), rejected


class _Offset:
    """The clock offset estimate, refreshed from the latest motion."""

    def __init__(self, options: FreehandOptions):
        self.options = options
        self.current: ClockOffset | None = None
        self.history: list[dict] = []
        self._last = -np.inf

    def update(self, em: TrackerReadings, t_em: np.ndarray, truth: TrackerReadings, t_truth: np.ndarray) -> bool:
        """Re-estimate when due; True when a new estimate was made."""
        span = t_em[-1] - t_em[0]
        due = self.current is None or (t_em[-1] - self._last >= self.options.refresh_s)
        if not due or span < self.options.warmup_s:
            return False
        found = estimate_clock_offset(t_em, em.position_m, em.quat_wxyz, t_truth, truth.position_m, truth.quat_wxyz,
                                      max_offset_s=self.options.max_offset_s)
        self._last = t_em[-1]
        if not found.ok or found.correlation < 0.5:  # not enough motion yet: keep the last estimate
            return False
        self.current = found
        self.history = (self.history + [found.to_json()])[-20:]
        return True


def _aux(journal, path, stored: dict | None) -> AuxiliaryTransforms:
    aux = load_auxiliary(path) if path else None
    if stored is None:
        return aux or AuxiliaryTransforms.identity()
    used = parse_auxiliary(stored.get("truth", {}).get("aux"), f"{journal} meta truth.aux")
    if aux is not None and not (np.allclose(aux.receiver2tip.as_matrix(), used.receiver2tip.as_matrix())
                                and np.allclose(aux.base2transmitter.as_matrix(), used.base2transmitter.as_matrix())):
        raise InputError(path, None, "--resume with other auxiliary transforms than the session's")
    return used


def run_freehand(journal: str | os.PathLike, samples: int | None, port: str, truth: str | None, *,
                 resume: bool = False, options: FreehandOptions = FreehandOptions(),
                 aux: str | os.PathLike | None = None, show_progress: bool = False,
                 on_station: Callable[[Station], None] | None = None,
                 open_stream: Callable | None = None) -> FreehandSummary:
    """Take freehand stations until the session has ``samples``; see the module docstring.

    ``open_stream(url, src, dst)`` opens a tracker (default: :func:`_open_stream`, the
    OpenIGTLink client behind :func:`arreg.tracking.tracker_port.open_tracker`).
    """
    stored = None
    if resume:
        with Journal.open(journal, writable=False) as j:
            stored = j.meta()
        if "freehand" not in stored:
            raise InputError(journal, "meta freehand", "--resume of a session that is not a freehand collection")
        for name, given, key in (("--port", port, "port"), ("--truth", truth, "truth_port")):
            if given is not None and given != stored.get(key):
                raise InputError(journal, f"meta {key}", f"--resume with {name} {given!r} but the session has "
                                                         f"{stored.get(key)!r}")
        port, truth = stored["port"], stored["truth_port"]
        options = FreehandOptions(stored["tracker_readings"], stored["truth_readings"],
                                  stored["freehand"]["max_skew_s"], options.still_s, options.warmup_s,
                                  options.refresh_s, options.max_offset_s, options.thresholds)
    if truth is None:
        raise InputError(None, "--truth", "an igtl:// --port pairs with a truth stream: --truth igtl://HOST:PORT/DEVICE")
    total = samples if samples is not None else (stored or {}).get("samples")
    if total is None or total < 1:
        raise InputError(None, "--samples", "required: how many stations the session takes (>= 1)")
    transforms = _aux(journal, aux, stored)
    open_stream = open_stream or _open_stream

    with contextlib.ExitStack() as stack:
        if resume:
            j = stack.enter_context(Journal.open(journal, planned_samples=total))
        else:
            Journal.check_new(journal, total)
        em_tracker = open_stream(port, "receiver", "transmitter")
        stack.callback(em_tracker.close)
        truth_tracker = open_stream(truth, "marker", "tracker")
        stack.callback(truth_tracker.close)
        meta = _meta(port, truth, total, options, transforms, em_tracker, truth_tracker)
        if resume:
            j.set_meta("samples", total)
            j.set_meta("resumed", stored.get("resumed", 0) + 1)
        else:
            j = stack.enter_context(Journal.create(journal, meta, planned_samples=total))
        streams = [_Stream(em_tracker), _Stream(truth_tracker)]
        for s in streams:
            stack.callback(s.close)
        with progress(disable=not show_progress) as bar:
            task = bar.add_task("stations", total=total, completed=len(j.committed()), status="warming up",
                                 unit="stations")
            state = _collect(j, streams, total, options, transforms, stored,
                             lambda text: bar.update(task, status=text),
                             lambda st: (bar.update(task, advance=1), on_station and on_station(st)))
        kept, rejected = j.counts()
        committed = len(j.committed())
    offset = state["offset"].current
    elapsed = time.monotonic() - state["started"]
    return FreehandSummary(str(journal), total, committed, kept, rejected, state["taken"], state["skew"],
                           state["skipped"], None if offset is None else offset.offset_s,
                           None if offset is None else offset.correlation,
                           round(state["taken"] / elapsed, 3) if elapsed > 0 else 0.0, port, truth)


def _open_stream(url: str, src: str, dst: str):
    """One of the two streams: a tracker whose readings are ``src2dst``."""
    from arreg.tracking.tracker_port import open_tracker

    return open_tracker(url, src=src, dst=dst)


def _meta(port, truth, total, options, aux, em_tracker, truth_tracker) -> dict:
    import platform

    return {"port": port, "truth_port": truth, "samples": int(total), "tracker_readings": options.tracker_readings,
            "truth_readings": options.truth_readings, "cutoffs": asdict(CutOffs()),
            "freehand": {"max_skew_s": options.max_skew_s, "still_s": options.still_s, "warmup_s": options.warmup_s,
                         "refresh_s": options.refresh_s, "thresholds": asdict(options.thresholds)},
            "devices": {"tracker": dict(em_tracker.meta()), "truth": dict(truth_tracker.meta())},
            "truth": {"kind": "streamed", "frames": "marker2tracker", "port": truth,
                      "names": {"tip": "marker", "base": "optical tracker"}, "aux": aux_to_json(aux)},
            "calibrations": {"auxiliary_transforms": aux_to_json(aux), "correction": None},
            "clock_offset": None, "skew_rejections": 0,
            "software": {"python": platform.python_version(), "numpy": np.__version__}}


def _collect(j: Journal, streams: list[_Stream], total: int, options: FreehandOptions, aux: AuxiliaryTransforms,
             stored: dict | None, status: Callable[[str], None], committed: Callable[[Station], None]) -> dict:
    """The station loop; returns the run's counts and the offset estimate."""
    done = j.committed()
    k = int(done.max()) + 1 if len(done) else 0
    n = len(done)
    offset = _Offset(options)  # a resumed session re-estimates: the devices' clocks may have moved
    state = {"offset": offset, "taken": 0, "skew": int((stored or {}).get("skew_rejections", 0)), "skipped": 0,
             "started": time.monotonic()}
    use_sender = None
    armed_after = -np.inf  # a still window must start after the body moved past this time
    waiting_for_motion = False
    last_station_end = -np.inf
    while n < total:
        time.sleep(0.05)
        for s in streams:
            if s.error is not None:
                raise TrackerError(f"{s.tracker.port}: {s.error}") if not isinstance(s.error, (InputError,
                                                                                             TrackerError)) else s.error
            if time.monotonic() - s.last_arrival > NO_DATA_TIMEOUT_S:
                raise InputError(s.tracker.port, None, f"no readings for {NO_DATA_TIMEOUT_S:.0f} s")
        if use_sender is None:
            first = [s.snapshot(OFFSET_WINDOW_S, False) for s in streams]
            if any(f is None or len(f) == 0 for f in first):
                continue
            use_sender = all(f.t_sender_s is not None for f in first)
        em, truth = (s.snapshot(OFFSET_WINDOW_S, use_sender) for s in streams)
        if em is None or truth is None or len(em) < 4 or len(truth) < 4:
            continue
        t_em, t_truth_own = _times(em, use_sender), _times(truth, use_sender)
        if offset.update(em, t_em, truth, t_truth_own):
            j.set_meta("clock_offset", {**offset.current.to_json(), "history": offset.history,
                                        "clock": "sender" if use_sender else "host"})
        if offset.current is None:
            status(f"warming up: move the body between stations ({t_em[-1] - t_em[0]:.0f} of "
                   f"{options.warmup_s:.0f} s)")
            continue
        t_truth = t_truth_own - offset.current.offset_s
        recent = t_em >= t_em[-1] - RECENT_S
        te = t_em[recent]
        still = (still_mask(t_em, em.position_m, em.quat_wxyz, te, options.thresholds)
                 & still_mask(t_truth, truth.position_m, truth.quat_wxyz, te, options.thresholds))
        if waiting_for_motion:
            moved = te[(~still) & (te > last_station_end)]
            if len(moved) == 0:
                status(f"station {n} of {total} taken: move to the next one")
                continue
            armed_after, waiting_for_motion = moved[0], False
        candidates = [(te[a], te[b]) for a, b in still_windows(te, still, options.still_s) if te[a] > armed_after]
        if not candidates:
            status(f"offset {1000 * offset.current.offset_s:+.1f} ms · hold still at station {n}")
            continue
        window = (candidates[0][0], candidates[0][0] + options.still_s)
        record, rejected = take_station(k, em, t_em, truth, t_truth, window, options, aux)
        state["skew"] += rejected
        last_station_end, waiting_for_motion = window[1], True
        if record is None:
            state["skipped"] += 1
            continue
        j.add_sample(record)
        j.set_meta("skew_rejections", state["skew"])
        state["taken"] += 1
        n += 1
        committed(Station(k, record.kept, rejected, offset.current.offset_s, record.noise))
        k += 1
    return state
