"""Fuzz campaign for the stream parser: random, truncated, duplicated, bit-flipped streams.

Each case encodes 1..12 valid records of a random layout (every output format, group
address byte, button byte, metal byte), applies ONE corruption event, cuts the bytes
into a random chunking and feeds them to ``StreamParser(layout, tail="hold")`` (the
driver's streaming mode), flushing once at the end (the line goes idle).

Every byte of the corrupted stream carries its origin: the index of the clean byte it
copies, or -1 for inserted garbage, and a flag if a bit flip changed it. An emitted
record (located by ``batch.offset``) is then exactly one of:

* **exact**: its bytes are clean bytes ``r*n .. r*n+n-1`` of sent record ``r``, unchanged;
  its decoded words, address and button must equal record ``r``'s;
* **damaged in place**: every clean byte in it sits at its own offset of one sent record,
  but some byte was flipped or replaced by garbage (no checksum exists to catch this);
* **forged**: made of garbage only (random bytes that look like a record);
* **mis-framed**: clean bytes at the wrong offset or from two records. Framing can only
  produce this from a *splice*: an event whose net byte count change is a non-zero
  multiple of the record length (e.g. exactly ``n`` bytes lost across a boundary).

"Back in sync within one record" means: a sent record is *intact* if its ``n`` bytes
arrive contiguous and unchanged; per corruption event at most ONE intact record is not
emitted, and it is the last intact record before the damaged span (its end is confirmed
by the next phasing byte, which the event destroyed or displaced). Every intact record
that starts after the damaged span is emitted. ``records_to_resync`` is that count of
intact records lost, maximised over all cases.
"""
from __future__ import annotations

import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_array_equal

from arreg.tracking.fob.parser import StreamParser, naive_parse
from arreg.tracking.fob.records import PHASING_BIT, Format, Layout, encode_record

FORMATS = list(Format)
KINDS = ("clean", "random", "truncate", "duplicate", "flip", "drop", "garbage")


def encode_batch(words, layout, address, button, metal) -> np.ndarray:
    """(R, n_bytes) uint8 records for (R, n_words) words: what :func:`encode_record` sends, vectorised."""
    w = np.asarray(words, dtype=np.int64) & 0xFFFF
    cols = [np.stack([(w >> 2) & 0x7F, (w >> 9) & 0x7F], axis=-1).reshape(len(w), -1)]
    for on, extra in ((layout.button, button), (layout.metal, metal), (layout.group, address)):
        if on:
            cols.append(np.asarray(extra, dtype=np.int64)[:, None] & 0x7F)
    rec = np.concatenate(cols, axis=1).astype(np.uint8)
    rec[:, 0] |= PHASING_BIT
    return rec


BARRIER_ZEROS = 64  # > any record length: a lone phasing byte then zeros ends every run


def corrupt(rng, clean: np.ndarray, n: int, kind: str):
    """One corruption event on one case's clean bytes.

    Returns ``(bytes, origin, modified, span, net)``: origin indexes ``clean`` (-1: inserted
    garbage), span is the clean byte range the event damaged, net the change in length.
    """
    size = clean.size
    origin = np.arange(size)
    modified = np.zeros(size, dtype=bool)
    data = clean
    a = int(rng.integers(0, size + 1))
    length = int(rng.integers(1, 2 * n + 1))
    span = (a, a)
    if kind == "random":
        data = rng.integers(0, 256, size=int(rng.integers(0, 8 * n)), dtype=np.uint8)
        origin, modified, span = np.full(data.size, -1), np.zeros(data.size, dtype=bool), (0, size)
    elif kind == "truncate":
        lo, hi = sorted(rng.integers(0, size + 1, size=2).tolist())
        data, origin, modified, span = data[lo:hi], origin[lo:hi], modified[lo:hi], (lo, hi)
    elif kind == "duplicate":
        b = min(a + length, size)
        keep = np.r_[0:b, a:b, b:size]
        data, origin, modified = data[keep], origin[keep], modified[keep]
        span = (b, b)  # the copy is inserted at b; everything before it arrives in place
    elif kind == "flip":
        k = int(rng.integers(1, 4))  # a burst: one random bit flipped in each of k consecutive bytes
        pos = np.minimum(a + np.arange(k), size - 1)
        data = data.copy()
        np.bitwise_xor.at(data, pos, (1 << rng.integers(0, 8, size=k)).astype(np.uint8))
        modified = data != clean  # two flips of one bit cancel
        span = (int(pos.min()), int(pos.max()) + 1)
    elif kind == "drop":
        b = min(a + length, size)
        keep = np.r_[0:a, b:size]
        data, origin, modified, span = data[keep], origin[keep], modified[keep], (a, b)
    elif kind == "garbage":
        junk = rng.integers(0, 256, size=length, dtype=np.uint8)
        data = np.concatenate((data[:a], junk, data[a:]))
        origin = np.concatenate((origin[:a], np.full(length, -1), origin[a:]))
        modified = np.concatenate((modified[:a], np.zeros(length, bool), modified[a:]))
    return data, origin, modified, span, data.size - size


def random_layout(rng) -> Layout:
    return Layout(FORMATS[rng.integers(len(FORMATS))], group=bool(rng.integers(2)),
                  button=bool(rng.integers(2)), metal=bool(rng.integers(4) == 0))


def make_block(rng, layout: Layout, n_cases: int, kinds=None) -> dict:
    """``n_cases`` corrupted streams of one layout, each ended by a barrier, back to back.

    The barrier (a phasing byte then zeros) confirms the case's last record exactly like
    :meth:`StreamParser.flush` and then opens an over-long run, so the next case starts
    from the same state as a fresh parser; no record can contain barrier bytes.
    """
    n = layout.n_bytes
    per_case = rng.integers(1, 13, size=n_cases)
    total = int(per_case.sum())
    sent = dict(words=rng.integers(-8192, 8192, size=(total, layout.format.n_words)) * 4,
                address=rng.integers(0, 128, size=total), button=rng.integers(0, 128, size=total),
                metal=rng.integers(0, 128, size=total))
    clean = encode_batch(sent["words"], layout, sent["address"], sent["button"], sent["metal"]).ravel()
    first_byte = np.concatenate(([0], np.cumsum(per_case) * n))
    kinds = kinds or [KINDS[k] for k in rng.integers(len(KINDS), size=n_cases)]
    barrier = np.zeros(1 + BARRIER_ZEROS, dtype=np.uint8)
    barrier[0] = PHASING_BIT
    parts, origins, mods, spans, nets, case_of, case_start = [], [], [], [], [], [], [0]
    for c, kind in enumerate(kinds):
        lo = int(first_byte[c])
        data, origin, modified, span, net = corrupt(rng, clean[lo:first_byte[c + 1]], n, kind)
        parts += [data, barrier]
        origins += [np.where(origin >= 0, origin + lo, -1), np.full(barrier.size, -1)]
        mods += [modified, np.zeros(barrier.size, bool)]
        case_of.append(np.full(data.size + barrier.size, c))
        case_start.append(case_start[-1] + data.size + barrier.size)
        spans.append((span[0] + lo, span[1] + lo))
        nets.append(net)
    return dict(layout=layout, sent=sent, data=np.concatenate(parts).tobytes(), origin=np.concatenate(origins),
                modified=np.concatenate(mods), case_of_byte=np.concatenate(case_of), kinds=np.array(kinds),
                kind_index=np.array([KINDS.index(k) for k in kinds]),
                span_start=np.array([s[0] for s in spans]), net=np.array(nets), case_start=np.array(case_start[:-1]),
                case_of_record=np.repeat(np.arange(n_cases), per_case))


def parse_in_chunks(parser, data: bytes, cuts) -> list:
    batches = []
    for lo, hi in zip([0, *cuts], [*cuts, len(data)]):
        batches.append(parser.feed(data[lo:hi]))
    batches.append(parser.flush())
    return batches


def classify(block: dict, batches: list) -> dict:
    """Per-block counts of exact / damaged / forged / mis-framed records, and per-case losses."""
    layout, sent, origin, modified = block["layout"], block["sent"], block["origin"], block["modified"]
    n = layout.n_bytes
    n_cases = len(block["kinds"])
    offsets = np.concatenate([b.offset for b in batches]).astype(np.int64)
    # what the driver keeps: records not right after discarded bytes (a case's first record
    # follows the barrier's discarded zeros; a fresh parser would not flag it)
    trusted = ~np.concatenate([b.after_discard for b in batches]) | np.isin(offsets, block["case_start"])
    idx = offsets[:, None] + np.arange(n)
    org, mod = origin[idx], modified[idx]
    genuine = org >= 0
    base = np.where(genuine, org - np.arange(n), -1)
    ref = base.max(axis=1)  # r*n when aligned
    forged = ~genuine.any(axis=1)
    aligned = np.all(~genuine | (base == ref[:, None]), axis=1) & (ref % n == 0) & ~forged
    exact = aligned & genuine.all(axis=1) & ~mod.any(axis=1)
    splice = (block["net"] != 0) & (block["net"] % n == 0) & np.isin(block["kinds"], ("drop", "duplicate"))
    misframed = ~aligned & ~forged
    mis_splice = misframed & splice[block["case_of_byte"][offsets]]
    r = ref[exact] // n
    mismatch = int(np.any(np.concatenate([b.words for b in batches])[exact] != sent["words"][r], axis=1).sum())
    for name, on in (("address", layout.group), ("button", layout.button), ("metal", layout.metal)):
        if on:
            mismatch += int((np.concatenate([getattr(b, name) for b in batches])[exact] != sent[name][r]).sum())
    # intact records: n contiguous unchanged clean bytes r*n .. r*n+n-1 somewhere in the stream
    heads = np.flatnonzero((origin >= 0) & (origin % n == 0))
    heads = heads[heads + n <= origin.size]
    win = origin[heads[:, None] + np.arange(n)]
    ok = np.all(win == win[:, :1] + np.arange(n), axis=1) & ~modified[heads[:, None] + np.arange(n)].any(axis=1)
    intact = np.unique(win[ok, 0] // n)
    lost = np.setdiff1d(intact, r)
    rec_case = block["case_of_record"]
    # the one intact record allowed to be lost: the last intact one ending before the damaged span
    before = intact[(intact + 1) * n <= block["span_start"][rec_case[intact]]]
    last_before = np.full(n_cases, -1)
    np.maximum.at(last_before, rec_case[before], before)
    lost_per_case = np.bincount(rec_case[lost], minlength=n_cases)
    not_just_before = np.bincount(rec_case[lost[lost != last_before[rec_case[lost]]]], minlength=n_cases)
    return dict(emitted=len(offsets), exact=int(exact.sum()), damaged=int((aligned & ~exact).sum()),
                forged=int(forged.sum()), misframed=int((misframed & ~mis_splice).sum()),
                misframed_splices=int(mis_splice.sum()), content_mismatch=mismatch,
                after_discard=int((~trusted).sum()), exact_after_discard=int((exact & ~trusted).sum()),
                damaged_trusted=int((aligned & ~exact & trusted).sum()), forged_trusted=int((forged & trusted).sum()),
                misframed_splices_trusted=int((mis_splice & trusted).sum()),
                damaged_trusted_by_kind=np.bincount(
                    block["kind_index"][block["case_of_byte"][offsets[aligned & ~exact & trusted]]],
                    minlength=len(KINDS)),
                lost_per_case=lost_per_case, not_just_before=not_just_before)


def run_block(rng, n_cases: int, kinds=None, max_cuts_per_case: int = 3, layout=None) -> dict:
    block = make_block(rng, layout or random_layout(rng), n_cases, kinds)
    data = block["data"]
    k = int(rng.integers(0, max_cuts_per_case * n_cases + 1))
    cuts = np.unique(rng.integers(0, len(data) + 1, size=k)).tolist()
    res = classify(block, parse_in_chunks(StreamParser(block["layout"], tail="hold"), data, cuts))
    res["bytes"] = len(data)
    return res


def assert_promises(res: dict) -> None:
    assert res["content_mismatch"] == 0, res
    assert res["misframed"] == 0, res  # only splices may mis-frame (see the module docstring)
    assert res["lost_per_case"].max(initial=0) <= 1 and res["not_just_before"].sum() == 0, res


def test_vectorised_encoder_matches_encode_record(rng):
    for fmt in FORMATS:
        for group, button, metal in ((False, False, False), (True, True, True), (True, False, False)):
            layout = Layout(fmt, group=group, button=button, metal=metal)
            words = rng.integers(-8192, 8192, size=(3, fmt.n_words)) * 4
            extra = rng.integers(0, 128, size=(3, 3))
            ours = encode_batch(words, layout, extra[:, 0], extra[:, 1], extra[:, 2])
            ref = [encode_record(w, layout, address=int(e[0]), button=int(e[1]), metal=int(e[2]))
                   for w, e in zip(words, extra)]
            assert ours.tobytes() == b"".join(ref)


def test_classifier_sees_a_mis_framed_record():
    """The oracle is not blind: a lenient parser ("at least n bytes") emits a shifted record."""
    from arreg.tracking.fob.parser import RecordBatch
    from arreg.tracking.fob.records import decode_words

    layout = Layout(Format.POSITION)
    rng = np.random.default_rng(5)
    block = make_block(rng, layout, 1, kinds=["clean"])
    data = np.frombuffer(block["data"], np.uint8)
    # duplicate byte 3 inside record 0: what the stream looks like, and what a lenient parser emits
    block.update(data=np.insert(data, 2, data[3]).tobytes(), origin=np.insert(block["origin"], 2, 3),
                 modified=np.insert(block["modified"], 2, False), case_of_byte=np.insert(block["case_of_byte"], 2, 0))
    shifted = np.frombuffer(block["data"], np.uint8)[:6]
    lenient = RecordBatch(decode_words(shifted)[None], None, None, None, np.array([0]), np.array([False]))
    res = classify(block, [lenient])
    assert res["misframed"] == 1 and res["exact"] == 0
    # the real parser drops the damaged record 0 and emits every other one exactly
    res = classify(block, parse_in_chunks(StreamParser(layout, tail="hold"), block["data"], [4]))
    assert res["misframed"] == 0 and res["exact"] == len(block["case_of_record"]) - 1
    assert res["lost_per_case"].sum() == 0


@pytest.mark.reliability
@pytest.mark.slow
def test_parser_fuzz_campaign(campaign):
    """>= 10^5 corrupted streams (10^6 at full scale): the serial parser's reliability figures."""
    n_cases = campaign.size(test=100_000, full=1_000_000)
    block_size = 64
    rng = np.random.default_rng(20261214)
    keys = ("bytes", "emitted", "exact", "damaged", "forged", "misframed", "misframed_splices", "content_mismatch",
            "after_discard", "exact_after_discard", "damaged_trusted", "forged_trusted", "misframed_splices_trusted")
    totals = dict.fromkeys(keys, 0)
    damaged_by_kind = np.zeros(len(KINDS), dtype=int)
    exceptions = broken = max_lost = done = 0
    first_failure = None
    t0 = time.perf_counter()
    while done < n_cases:
        k = min(block_size, n_cases - done)
        done += k
        try:
            res = run_block(rng, k)
        except Exception as exc:  # noqa: BLE001 - the figure is "exceptions escaping the parser"
            exceptions += 1
            first_failure = first_failure or f"block at case {done - k}: {type(exc).__name__}: {exc}"
            continue
        for key in keys:
            totals[key] += res[key]
        damaged_by_kind += res["damaged_trusted_by_kind"]
        max_lost = max(max_lost, int(res["lost_per_case"].max(initial=0)))
        try:
            assert_promises(res)
        except AssertionError as exc:
            broken += 1
            first_failure = first_failure or str(exc)[:2000]
    elapsed = time.perf_counter() - t0
    campaign.record("parser_fuzz", cases=n_cases, bytes=totals["bytes"], exceptions=exceptions,
                    records_emitted=totals["emitted"], exact=totals["exact"], damaged_in_place=totals["damaged"],
                    forged_from_garbage=totals["forged"], misframed=totals["misframed"],
                    misframed_splices=totals["misframed_splices"], content_mismatch=totals["content_mismatch"],
                    after_discard=totals["after_discard"], exact_after_discard=totals["exact_after_discard"],
                    damaged_not_after_discard=totals["damaged_trusted"],
                    damaged_not_after_discard_by_kind=dict(zip(KINDS, damaged_by_kind.tolist())),
                    forged_not_after_discard=totals["forged_trusted"],
                    misframed_splices_not_after_discard=totals["misframed_splices_trusted"],
                    max_records_to_resync=max_lost, blocks_breaking_a_promise=broken,
                    cases_per_s=round(n_cases / elapsed), seconds=round(elapsed, 1))
    assert exceptions == 0 and broken == 0, first_failure
    assert totals["misframed"] == 0 and totals["content_mismatch"] == 0 and max_lost <= 1
    assert totals["exact"] > n_cases  # the campaign decoded real records, not only rejections


# --- hypothesis properties (shrinking) -------------------------------------------------------------

@settings(max_examples=300, deadline=None)
@given(st.integers(0, 2**32 - 1), st.sampled_from(KINDS), st.integers(0, 12))
def test_one_corruption_event_keeps_the_promises(seed, kind, cuts):
    """One case, one event, up to 12 random cuts: shrinks to the smallest failing stream."""
    assert_promises(run_block(np.random.default_rng(seed), 1, kinds=[kind], max_cuts_per_case=cuts))


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=400), st.lists(st.integers(0, 400), max_size=8),
       st.sampled_from([Layout(Format.POSITION_QUATERNION, group=True), Layout(Format.POSITION),
                        Layout(Format.MATRIX, button=True)]))
def test_any_byte_stream_in_any_chunking_parses_like_the_whole_stream(data, cuts, layout):
    """Hold mode is chunking-invariant: fed in pieces and flushed, it emits what naive_parse does."""
    cuts = sorted({c for c in cuts if c < len(data)})
    p = StreamParser(layout, tail="hold")
    batches = parse_in_chunks(p, data, cuts)
    framed = naive_parse(data, layout)
    got = np.concatenate([b.words for b in batches]).reshape(-1, layout.format.n_words)
    assert_array_equal(got, np.array([w for w, _ in framed]).reshape(-1, layout.format.n_words))
    assert p.records == len(framed)
    whole = StreamParser(layout, tail="hold")
    ref = [whole.feed(data), whole.flush()]
    for name in ("offset", "after_discard"):
        assert_array_equal(np.concatenate([getattr(b, name) for b in batches]),
                           np.concatenate([getattr(b, name) for b in ref]))
    assert (p.resyncs, p.discarded_bytes) == (whole.resyncs, whole.discarded_bytes)
    for b in batches:
        for o in b.offset:  # every emitted record starts at a phasing byte with none in the next n-1
            rec = data[o:o + layout.n_bytes]
            assert rec[0] & PHASING_BIT and not any(x & PHASING_BIT for x in rec[1:])
