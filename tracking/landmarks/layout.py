"""The fixture file (``assets/fixtures/*.toml``): board, printed grid, tags, circles.

Board frame: origin at the centre, x right and y up as the print is read, z out of the
printed face, metres. Tag corners are listed in the order OpenCV's
``SOLVEPNP_IPPE_SQUARE`` wants and :mod:`arreg.tracking.landmarks.apriltags` returns:
top-left, top-right, bottom-right, bottom-left of the tag as printed, i.e. tag-frame
``(-L/2, L/2), (L/2, L/2), (L/2, -L/2), (-L/2, -L/2)``.

:func:`load_fixture` refuses a board that cannot be printed or measured
(:mod:`arreg.tracking.landmarks.fixture_checks`); every refusal is one line naming the file,
the line and TOML key, and the tags concerned, e.g.
``board-a4.toml: line 17: [tags] size_m: expected float, got 'x'``.

The held-out tags (``[tags] holdout``) are measured, never used for correction; without the
key, the tag nearest the board centre is held out (lowest id on a tie).
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field, fields

import numpy as np

from arreg.calib.errors import InputError
from arreg.calib.input_files import load_toml, locate_toml_error, read_text
from arreg.calib.provenance import file_sha256
from arreg.tracking.resources import ASSETS_DIR

DEFAULT_FIXTURE = ASSETS_DIR / "fixtures" / "board.toml"
TAG_CORNER_SIGNS = np.array([[-1, 1], [1, 1], [1, -1], [-1, -1]], dtype=float)


@dataclass(frozen=True)
class Circle:
    """A two-colour circular landmark on the board (centre in board metres)."""

    centre_m: np.ndarray
    outer_radius_m: float
    inner_radius_m: float
    outer_rgb: tuple[int, int, int]
    inner_rgb: tuple[int, int, int]


@dataclass(frozen=True, eq=False)
class Fixture:
    """Everything printed on the calibration board; ``holdout_tags`` are the tags a pipeline run
    measures and never corrects with; ``source`` the TOML and ``sha256`` its bytes' hash."""

    width_m: float
    height_m: float
    texels_per_m: float
    board_rgb: tuple[int, int, int]
    grid_spacing_m: float
    grid_line_width_m: float
    grid_rgb: tuple[int, int, int]
    tag_family: str
    tag_size_m: float
    quiet_zone_m: float
    tag_centres_m: dict[int, np.ndarray]
    circles: list[Circle] = field(default_factory=list)
    holdout_tags: tuple[int, ...] = ()
    source: str = ""
    sha256: str = ""

    def __eq__(self, other) -> bool:
        if not isinstance(other, Fixture):
            return NotImplemented
        return all(_same(getattr(self, f.name), getattr(other, f.name)) for f in fields(self))

    __hash__ = None

    def record(self) -> dict:
        """What a result stores about the board it was made with: ``{"file", "path", "sha256"}``."""
        return {"file": os.path.basename(self.source), "path": os.path.abspath(self.source), "sha256": self.sha256}

    @property
    def tag_ids(self) -> list[int]:
        return sorted(self.tag_centres_m)

    def tag_corners(self, tag_id: int) -> np.ndarray:
        """Board-frame corners (4, 3) of one tag: TL, TR, BR, BL (see module docstring)."""
        c = self.tag_centres_m[tag_id]
        xy = c + TAG_CORNER_SIGNS * (self.tag_size_m / 2)
        return np.column_stack([xy, np.zeros(4)])

    def all_tag_corners(self) -> tuple[np.ndarray, np.ndarray]:
        """``(ids (T,), corners (T, 4, 3))`` for every tag, ids ascending."""
        ids = np.array(self.tag_ids)
        return ids, np.stack([self.tag_corners(i) for i in ids])

    def tag_object_points(self) -> np.ndarray:
        """One tag's corners (4, 3) in its own frame, the order IPPE_SQUARE requires."""
        return np.column_stack([TAG_CORNER_SIGNS * (self.tag_size_m / 2), np.zeros(4)])

    def _grid_lines(self, axis: int) -> np.ndarray:
        half = (self.width_m, self.height_m)[axis] / 2
        n = int(np.floor(half / self.grid_spacing_m + 1e-9))
        return np.arange(-n, n + 1) * self.grid_spacing_m

    def grid_xs(self) -> np.ndarray:
        return self._grid_lines(0)

    def grid_ys(self) -> np.ndarray:
        return self._grid_lines(1)

    def covered_by_tag(self, xy: np.ndarray) -> np.ndarray:
        """Mask (N,) of board points (N, 2) hidden under a tag or its quiet zone."""
        half = self.tag_size_m / 2 + self.quiet_zone_m
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        hidden = np.zeros(len(xy), dtype=bool)
        for c in self.tag_centres_m.values():
            hidden |= np.all(np.abs(xy - c) <= half + 1e-12, axis=1)
        for circle in self.circles:
            hidden |= np.linalg.norm(xy - circle.centre_m, axis=1) <= circle.outer_radius_m + self.grid_line_width_m
        return hidden

    def grid_points(self) -> np.ndarray:
        """Visible grid intersections (N, 3) in the board frame (not under tags or circles)."""
        gx, gy = np.meshgrid(self.grid_xs(), self.grid_ys())
        xy = np.column_stack([gx.ravel(), gy.ravel()])
        xy = xy[~self.covered_by_tag(xy)]
        return np.column_stack([xy, np.zeros(len(xy))])

    def grid_crossings(self) -> np.ndarray:
        """Grid intersections (N, 3), board frame, whose four arms are all printed: not on the
        board's border, not next to a tag's quiet zone or a circle (what the pipeline measures)."""
        s = self.grid_spacing_m
        p = self.grid_points()
        xy = p[:, :2]
        ok = (np.abs(xy[:, 0]) < self.width_m / 2 - s / 2) & (np.abs(xy[:, 1]) < self.height_m / 2 - s / 2)
        for d in ([s / 2, 0], [-s / 2, 0], [0, s / 2], [0, -s / 2]):
            ok &= ~self.covered_by_tag(xy + d)
        return p[ok]


def _same(a, b) -> bool:
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return type(a) is type(b) and len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, np.ndarray):
        return isinstance(b, np.ndarray) and np.array_equal(a, b)
    if isinstance(a, Circle):
        return isinstance(b, Circle) and all(_same(getattr(a, f.name), getattr(b, f.name)) for f in fields(a))
    return a == b


def nearest_centre_tag(centres: dict[int, np.ndarray]) -> int:
    """The tag whose centre is nearest the board centre (lowest id on a tie): the default hold-out."""
    return min(centres, key=lambda i: (round(float(np.linalg.norm(centres[i])), 9), i))


def _get(d: dict, path: str, key: str, kind, where: str):
    if key not in d:
        raise InputError(path, f"[{where}] {key}", "missing")
    value = d[key]
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if not isinstance(value, kind) or isinstance(value, bool):
        raise InputError(path, f"[{where}] {key}", f"expected {kind.__name__}, got {value!r}")
    if kind is float and not math.isfinite(value):  # TOML has nan and inf literals
        raise InputError(path, f"[{where}] {key}", f"must be finite, got {value!r}")
    return value


def _rgb(d: dict, path: str, key: str, where: str) -> tuple[int, int, int]:
    v = _get(d, path, key, list, where)
    if len(v) != 3 or not all(isinstance(c, int) and 0 <= c <= 255 for c in v):
        raise InputError(path, f"[{where}] {key}", f"expected three integers 0..255, got {v!r}")
    return tuple(v)


def read_toml(path: str | os.PathLike) -> dict:
    """A TOML file as a dict; missing or malformed files are an :class:`InputError`."""
    return load_toml(path)


def load_fixture(path: str | os.PathLike = DEFAULT_FIXTURE) -> Fixture:
    """Parse and check a fixture TOML; any problem is an :class:`InputError` located by line and key."""
    from arreg.tracking.landmarks.fixture_checks import check_fixture

    path = os.fspath(path)
    d = read_toml(path)
    try:
        fixture = _parse(d, path)
        check_fixture(fixture)
    except InputError as exc:
        raise locate_toml_error(exc, read_text(path)[0]) from None
    return fixture


def _holdout(t: dict, path: str, centres: dict[int, np.ndarray]) -> tuple[int, ...]:
    if "holdout" not in t:
        return (nearest_centre_tag(centres),) if centres else ()
    v = _get(t, path, "holdout", list, "tags")
    if not all(isinstance(i, int) and not isinstance(i, bool) for i in v):
        raise InputError(path, "[tags] holdout", f"expected a list of tag ids, got {v!r}")
    return tuple(v)


def _parse(d: dict, path: str) -> Fixture:
    for section in ("board", "grid", "tags"):
        if not isinstance(d.get(section), dict):
            raise InputError(path, f"[{section}]", "missing section")
    b, g, t = d["board"], d["grid"], d["tags"]
    tpm = _get(b, path, "texels_per_m", float, "board")
    size = _get(t, path, "size_m", float, "tags")
    family = _get(t, path, "family", str, "tags")
    if family != "tag36h11":
        raise InputError(path, "[tags] family", f"only tag36h11 is supported, got {family!r}")
    centres: dict[int, np.ndarray] = {}
    for i, row in enumerate(_get(t, path, "layout", list, "tags")):
        if not (isinstance(row, list) and len(row) == 3 and isinstance(row[0], int) and not isinstance(row[0], bool)
                and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                        for v in row[1:])):
            raise InputError(path, f"[tags] layout[{i}]", f"expected [id, x, y], got {row!r}")
        if row[0] in centres:
            first = list(centres).index(row[0])
            raise InputError(path, f"[tags] layout[{i}]", f"duplicate tag id {row[0]} (also layout[{first}])")
        if not 0 <= row[0] < 587:
            raise InputError(path, f"[tags] layout[{i}]", f"tag36h11 ids are 0..586, got {row[0]}")
        centres[row[0]] = np.array(row[1:], dtype=float)
    circles = []
    raw_circles = d.get("circles", [])
    if not (isinstance(raw_circles, list) and all(isinstance(c, dict) for c in raw_circles)):
        raise InputError(path, "[[circles]]", "expected an array of tables")
    for i, c in enumerate(raw_circles):
        where = f"circles[{i}]"
        centre = _get(c, path, "centre", list, where)
        if len(centre) != 2 or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                                       for v in centre):
            raise InputError(path, f"[{where}] centre", f"expected [x, y], got {centre!r}")
        circles.append(Circle(np.array(centre, float), _get(c, path, "outer_radius_m", float, where),
                              _get(c, path, "inner_radius_m", float, where),
                              _rgb(c, path, "outer_rgb", where), _rgb(c, path, "inner_rgb", where)))
    return Fixture(
        width_m=_get(b, path, "width_m", float, "board"), height_m=_get(b, path, "height_m", float, "board"),
        texels_per_m=tpm, board_rgb=_rgb(b, path, "rgb", "board"),
        grid_spacing_m=_get(g, path, "spacing_m", float, "grid"),
        grid_line_width_m=_get(g, path, "line_width_m", float, "grid"), grid_rgb=_rgb(g, path, "rgb", "grid"),
        tag_family=family, tag_size_m=size, quiet_zone_m=_get(t, path, "quiet_zone_m", float, "tags"),
        tag_centres_m=centres, circles=circles, holdout_tags=_holdout(t, path, centres), source=path,
        sha256=file_sha256(path))
