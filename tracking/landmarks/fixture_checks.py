"""What makes a fixture printable and measurable; :func:`check_fixture` refuses the rest.

Every refusal is an :class:`~arreg.calib.errors.InputError` naming the TOML key (``[tags]
layout[i]``, ``[circles[k]] centre``, ...; :func:`arreg.tracking.landmarks.layout.load_fixture`
puts the key's line in front) and the tags (ids) or circles concerned:

* sizes that are not positive (a circle's inner radius must be below its outer one);
* a tag whose edges or cells fall between texels (the print would resample it);
* two tags whose quiet zones overlap, a tag (with its quiet zone) over a circle, two circles
  over each other; a tag, its quiet zone or a circle past the board's edge;
* fewer than :data:`MIN_GRID_CROSSINGS` full grid crossings left visible between the tags and
  circles (:meth:`~arreg.tracking.landmarks.layout.Fixture.grid_crossings`);
* a held-out tag that is not on the board, or held-out tags that leave no tag to correct with.

Duplicate and out-of-range ids are refused while parsing (``layout.py``). Touching is allowed:
quiet zones may meet edge to edge, as the packaged board's do.
"""
from __future__ import annotations

import itertools

import numpy as np

from arreg.calib.errors import InputError

# Grid crossings with four printed arms, over the whole board. The pipeline measures
# misregistration at the crossings in view plus the held-out tags' corners: with fewer than 8 on
# the board, a frame that sees part of it has only a handful (one or two tags' worth) to measure.
MIN_GRID_CROSSINGS = 8
EPS_M = 1e-9  # metres of slack for layouts written to the millimetre (0.1 + 0.2 != 0.3)


def _tag_key(fixture, tag_id: int) -> str:
    return f"[tags] layout[{list(fixture.tag_centres_m).index(tag_id)}]"


def _positive(fixture) -> None:
    f = fixture
    for where, value, strict in (("[board] width_m", f.width_m, True), ("[board] height_m", f.height_m, True),
                                 ("[board] texels_per_m", f.texels_per_m, True),
                                 ("[grid] spacing_m", f.grid_spacing_m, True),
                                 ("[grid] line_width_m", f.grid_line_width_m, True),
                                 ("[tags] size_m", f.tag_size_m, True), ("[tags] quiet_zone_m", f.quiet_zone_m, False)):
        if value < 0 or (strict and value == 0):
            raise InputError(f.source, where, f"must be {'positive' if strict else '>= 0'}, got {value!r}")
    for k, c in enumerate(f.circles):
        if not 0 < c.inner_radius_m < c.outer_radius_m:
            raise InputError(f.source, f"[circles[{k}]] inner_radius_m",
                             f"circle {k}: need 0 < inner_radius_m < outer_radius_m, got {c.inner_radius_m!r} "
                             f"and {c.outer_radius_m!r}")
    if not f.tag_centres_m:
        raise InputError(f.source, "[tags] layout", "no tags")


def _whole_texels(fixture) -> None:
    """Tags are printed cell by cell: cells and edges must be whole texels or they get resampled."""
    f, tpm = fixture, fixture.texels_per_m
    for tag_id, c in f.tag_centres_m.items():
        edges = np.concatenate([c - f.tag_size_m / 2, [f.tag_size_m / 8]]) * tpm
        if np.any(np.abs(edges - np.round(edges)) > 1e-6):
            raise InputError(f.source, _tag_key(f, tag_id),
                             f"tag {tag_id}: edges/cells not on whole texels at {tpm:g} texels/m")


def _square_circle_gap(centre: np.ndarray, half: float, circle) -> float:
    """Distance from a circle's edge to an axis-aligned square (negative: they overlap)."""
    d = np.maximum(np.abs(circle.centre_m - centre) - half, 0.0)
    return float(np.linalg.norm(d)) - circle.outer_radius_m


def _placement(fixture) -> None:
    f = fixture
    half = f.tag_size_m / 2 + f.quiet_zone_m
    bw, bh = f.width_m / 2, f.height_m / 2
    for tag_id, c in f.tag_centres_m.items():
        if abs(c[0]) + half > bw + EPS_M or abs(c[1]) + half > bh + EPS_M:
            raise InputError(f.source, _tag_key(f, tag_id),
                             f"tag {tag_id} with its quiet zone leaves the {f.width_m:g} x {f.height_m:g} m board")
    for a, b in itertools.combinations(f.tag_centres_m, 2):
        if np.all(np.abs(f.tag_centres_m[a] - f.tag_centres_m[b]) < 2 * half - EPS_M):
            raise InputError(f.source, _tag_key(f, b),
                             f"tags {a} and {b} overlap (with their {f.quiet_zone_m:g} m quiet zones)")
    for k, circle in enumerate(f.circles):
        where = f"[circles[{k}]] centre"
        x, y = circle.centre_m
        if abs(x) + circle.outer_radius_m > bw + EPS_M or abs(y) + circle.outer_radius_m > bh + EPS_M:
            raise InputError(f.source, where, f"circle {k} leaves the {f.width_m:g} x {f.height_m:g} m board")
        for tag_id, c in f.tag_centres_m.items():
            if _square_circle_gap(c, half, circle) < -EPS_M:
                raise InputError(f.source, where, f"circle {k} overlaps tag {tag_id} (with its quiet zone)")
    for (i, ci), (j, cj) in itertools.combinations(enumerate(f.circles), 2):
        if np.linalg.norm(ci.centre_m - cj.centre_m) < ci.outer_radius_m + cj.outer_radius_m - EPS_M:
            raise InputError(f.source, f"[circles[{j}]] centre", f"circles {i} and {j} overlap")


def _measurable(fixture) -> None:
    f = fixture
    n = len(f.grid_crossings())
    if n < MIN_GRID_CROSSINGS:
        raise InputError(f.source, "[grid] spacing_m",
                         f"only {n} full grid crossings are left visible between the tags and circles "
                         f"(need >= {MIN_GRID_CROSSINGS})")
    missing = [t for t in f.holdout_tags if t not in f.tag_centres_m]
    if missing:
        raise InputError(f.source, "[tags] holdout", f"held-out tag {missing[0]} is not on the board "
                                                     f"(its tags: {', '.join(map(str, f.tag_ids))})")
    if len(set(f.holdout_tags)) != len(f.holdout_tags):
        raise InputError(f.source, "[tags] holdout", f"repeats a tag id: {list(f.holdout_tags)}")
    if set(f.tag_centres_m) <= set(f.holdout_tags):
        raise InputError(f.source, "[tags] holdout",
                         f"holds out every tag ({', '.join(map(str, f.tag_ids))}): none is left to correct with")


def check_fixture(fixture) -> None:
    """Refuse ``fixture`` (a parsed :class:`~arreg.tracking.landmarks.layout.Fixture`) when it
    cannot be printed or measured (see the module docstring)."""
    _positive(fixture)
    _whole_texels(fixture)
    _placement(fixture)
    _measurable(fixture)
