"""``FobConfig.accept_in_sync``: a complete record accepted at once while the stream is in
sync, instead of after the idle line (``arreg serve``'s latency; see the driver's module doc)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from arreg.calib import rotations as rot
from arreg.tracking.fob.driver import IN_SYNC_RECORDS, PLAUSIBLE_TOL, FobDriver
from arreg.tracking.fob.records import Format, Layout, decode_words_one, encode_pose, encode_words
from arreg.tracking.fob.transport import InProcessSerial
from arreg.tracking.readings import TrackerReadings
from tests.tracking.fob.conftest import fast_config, head_emulator


@pytest.mark.parametrize("birds, ert", [(1, False), (2, True)])
def test_in_sync_readings_are_the_idle_wait_readings(birds, ert):
    got = {}
    for accept in (False, True):
        fob = FobDriver(InProcessSerial(head_emulator(birds=birds, ert=ert), timeout=0.1),
                        fast_config(birds=birds, ert=ert, format=Format.POSITION_QUATERNION, accept_in_sync=accept))
        fob.initialize()
        got[accept] = (TrackerReadings.concat(fob.readings(300)), fob)
    (slow, f0), (fast, f1) = got[False], got[True]
    assert_array_equal(fast.bird, slow.bird)
    assert_array_equal(fast.position_m, slow.position_m)
    assert_array_equal(fast.quat_wxyz, slow.quat_wxyz)
    assert f0.accepted_in_sync == 0
    # every read ends in a held record; all but the first IN_SYNC_RECORDS are taken at once
    assert f1.accepted_in_sync >= 300 // birds - IN_SYNC_RECORDS - 1
    assert f1.health()["accepted_in_sync"] == f1.accepted_in_sync


class ScriptedPort:
    """A streaming Flock whose reads return the given chunks in turn (then nothing)."""

    def __init__(self, chunks):
        self.chunks = list(chunks)
        self.t = 0.0
        self.sleeps = []
        self.timeout = 0.1

    def read(self, size=1):
        self.t += 0.01
        return self.chunks.pop(0) if self.chunks else b""

    @property
    def in_waiting(self):
        return 0

    def monotonic(self):
        return self.t

    def sleep(self, s):
        self.sleeps.append(s)
        self.t += s

    def write(self, data):
        return len(data)

    def flush(self):
        pass

    def reset_input_buffer(self):
        pass


def _record(rng, fmt=Format.POSITION_QUATERNION) -> bytes:
    q = rot.normalize(rng.normal(size=4))
    return encode_words(encode_pose(rng.uniform(-0.5, 0.5, 3), q, fmt, 36.0))


def test_a_byte_inside_a_record_ends_the_run_and_the_next_records_wait_for_the_idle_line():
    rng = np.random.default_rng(3)
    clean = [_record(rng) for _ in range(IN_SYNC_RECORDS + 2)]
    damaged = _record(rng)
    hurt = damaged[:5] + b"\x11" + damaged[5:]  # a non-phasing byte inside the record
    after = [_record(rng) for _ in range(3)]
    n = len(damaged)
    port = ScriptedPort([*clean, hurt[:n], hurt[n:] + after[0], *after[1:]])
    fob = FobDriver(port, fast_config(format=Format.POSITION_QUATERNION, accept_in_sync=True))
    fob.streaming = True
    out = TrackerReadings.concat(fob.readings(len(clean) + 2))
    # the first IN_SYNC_RECORDS records each waited for the idle line; the rest of the clean
    # run, and the damaged record's first n bytes, were taken at once
    assert fob.accepted_in_sync == len(clean) - IN_SYNC_RECORDS + 1
    # the damaged record's first n bytes were taken at once and dropped by the content check
    # (its quaternion words are shifted by a byte); the byte left over is an overrun
    assert fob.implausible == 1 and fob.parser.overruns == 1
    # the record after the leftover byte follows discarded bytes (distrusted); the next two
    # come after the run ended, so each waited for the idle line again
    assert fob.distrusted == 1 and len(out) == len(clean) + 2
    assert len(port.sleeps) == IN_SYNC_RECORDS + len(after)


def _inserted_byte_passes(rng, layout: Layout, trials: int) -> float:
    """Of ``trials`` records with one random byte inserted inside, the fraction whose first
    ``n`` bytes look complete and pass the driver's plausibility check (address and norm)."""
    n, fmt = layout.n_bytes, layout.format
    passed = 0
    for _ in range(trials):
        rec = bytearray(_record(rng, fmt)) + (b"\x02" if layout.group else b"")
        k = int(rng.integers(1, n))
        first = (rec[:k] + bytes([int(rng.integers(0, 256))]) + rec[k:])[:n]
        if any(b & 0x80 for b in first[1:]) or (layout.group and first[-1] not in (1, 2)):
            continue
        q = [w / 32768.0 for w in decode_words_one(first, fmt.n_words)[-4:]]
        passed += abs(math.sqrt(sum(c * c for c in q)) - 1.0) < PLAUSIBLE_TOL
    return passed / trials


def test_how_often_a_byte_inserted_inside_a_record_passes_unseen():
    """The figures of the driver's module doc: 1.7 % standalone, 0.1 % in group mode."""
    rng = np.random.default_rng(0)
    alone = _inserted_byte_passes(rng, Layout(Format.POSITION_QUATERNION), 20000)
    group = _inserted_byte_passes(rng, Layout(Format.POSITION_QUATERNION, group=True), 20000)
    assert 0.008 < alone < 0.03
    assert group < 0.004 and group < alone / 5
