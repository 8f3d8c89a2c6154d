"""Load and validate a lab TOML against a schema; every problem is an ``InputError`` naming the key.

The schema is data (:data:`SCHEMA`): a table maps keys to :class:`Spec` (a value) or to a
nested table; ``[table]`` in a one-element list is a TOML array of tables (``[[crt]]``).
Unknown keys, wrong types, wrong shapes and out-of-range values are all rejected so a typo
in a lab file can never silently fall back to a default.

A variant lab says ``extends = "unc-lab.toml"`` (a path relative to its own file) and lists
only what differs, so the room has one source of truth (:func:`merged_lab_data`): its tables
are merged key by key into the base's, its values replace the base's, and its arrays of
tables (``[[metal_object]]``, ``[[crt]]`` ...) are APPENDED to the base's - a variant adds
metal to a room, it cannot take any away. A variant must give its own ``name``.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from arreg.calib.errors import InputError
from arreg.calib.input_files import load_toml


@dataclass(frozen=True)
class Spec:
    """One value: ``kind`` in float/int/str/vec3/mat3, inclusive range ``lo``/``hi`` (each element),
    ``choices`` for strings; ``default`` None means required."""

    kind: str
    lo: float | None = None
    hi: float | None = None
    choices: tuple[str, ...] | None = None
    default: Any = None


def _F(lo=None, hi=None, default=None) -> Spec:
    return Spec("float", lo, hi, default=default)


def _I(lo=None, hi=None, default=None) -> Spec:
    return Spec("int", lo, hi, default=default)


def _V(lo=-100.0, hi=100.0, default=None) -> Spec:
    """A 3-vector; positions default to a +-100 m sanity range."""
    return Spec("vec3", lo, hi, default=default)


_EYE = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]

# The paper's reference numbers a survey prints beside the simulated ones.
_PAPER = {
    "label": Spec("str"),
    "mean_position_mm": _F(0.0), "max_position_mm": _F(0.0),
    "mean_orientation_deg": _F(0.0), "max_orientation_deg": _F(0.0),
}

SCHEMA: dict = {
    "name": Spec("str"),
    "description": Spec("str", default=""),
    "device": {
        "measurement_rate_hz": _F(20.0, 144.0),
        "hemisphere": Spec("str", choices=("forward", "aft", "right", "left", "lower", "upper"), default="lower"),
        "solver_iterations": _I(1, 50, default=8),
    },
    "transmitter": {"coil_matrix": Spec("mat3", -2.0, 2.0, default=_EYE)},
    "receiver": {
        "serial": Spec("str"),
        "coil_matrix": Spec("mat3", -2.0, 2.0),
        "field_noise": _F(0.0, 1.0),
    },
    "floor": {"depth_m": _F(0.1, 20.0), "coefficient": _F(-1.0, 1.0)},
    "conduit": [{
        "start_m": _V(), "end_m": _V(), "segments": _I(1, 1000),
        "axial_polarizability_m2": _F(0.0, 1.0), "transverse_polarizability_m2": _F(0.0, 1.0, default=0.0),
    }],
    "crt": [{"position_m": _V(), "polarizability_m3": _F(0.0, 10.0)}],
    # Any other compact steel object (a cart, a cabinet): an induced sphere like a CRT's.
    "metal_object": [{"name": Spec("str", default=""), "position_m": _V(), "polarizability_m3": _F(0.0, 10.0)}],
    # The same, brought into the room at enters_at_s (simulated seconds: the trajectory's clock)
    # at from_m and moved in a straight line to to_m over duration_s, then left there.
    "moving_object": [{"name": Spec("str", default=""), "from_m": _V(), "to_m": _V(),
                       "polarizability_m3": _F(0.0, 10.0), "enters_at_s": _F(0.0, 1.0e6),
                       "duration_s": _F(0.0, 1.0e6)}],
    "faro": {
        "base_position_m": _V(), "base_euler_zyx_deg": _V(-360.0, 360.0),
        "rod_position_m": _V(-2.0, 2.0), "rod_euler_zyx_deg": _V(-360.0, 360.0),
        "frame_position_m": _V(), "frame_euler_zyx_deg": _V(-360.0, 360.0),
        "position_sigma_m": _F(0.0, 0.01), "angle_sigma_deg": _F(0.0, 5.0),
        "reach_m": _F(0.1, 5.0), "min_reach_m": _F(0.0, 5.0),
        "reading_rate_hz": _F(1.0, 1000.0),
    },
    "operator": {
        "tracker_readings": _I(1, 1000, default=11), "truth_readings": _I(1, 1000, default=3),
        "min_range_m": _F(0.05, 10.0), "max_range_m": _F(0.1, 10.0),
        "elevation_sigma_deg": _F(0.0, 90.0), "roll_sigma_deg": _F(0.0, 90.0), "max_tilt_deg": _F(0.0, 90.0),
        "tremor_amplitude_m": _F(0.0, 0.01), "tremor_angle_deg": _F(0.0, 5.0), "tremor_hz": _F(0.1, 50.0),
        "moving_fraction": _F(0.0, 1.0),
        "moving_speed_median_m_s": _F(0.0, 5.0), "moving_angular_speed_median_deg_s": _F(0.0, 500.0),
        "moving_spread": _F(0.0, 3.0),
    },
    "volume": {"min_m": _V(), "max_m": _V()},
    "survey": {
        "region": Spec("str", choices=("volume", "shell")),
        "min_range_m": _F(0.05, 10.0, default=0.2), "max_range_m": _F(0.1, 10.0, default=2.0),
        "sweep_position_m": _V(),
        "paper": _PAPER,
        "paper_session": _PAPER,
    },
}

# Tables that may be left out (they become None): no metal, perfect transmitter, no reference.
OPTIONAL_TABLES = {"floor", "transmitter", "survey.paper_session"}


def _fail(path, key: str, reason: str):
    raise InputError(path, f"key {key}", reason)


def _value(path, key: str, spec: Spec, raw: Any) -> Any:
    if spec.kind == "str":
        if not isinstance(raw, str):
            _fail(path, key, f"must be a string, got {type(raw).__name__}")
        if spec.choices and raw not in spec.choices:
            _fail(path, key, f"must be one of {', '.join(spec.choices)}, got {raw!r}")
        return raw
    if spec.kind == "int":
        if not isinstance(raw, int) or isinstance(raw, bool):
            _fail(path, key, f"must be an integer, got {type(raw).__name__}")
        value = raw
    elif spec.kind == "float":
        if not isinstance(raw, (int, float)) or isinstance(raw, bool):
            _fail(path, key, f"must be a number, got {type(raw).__name__}")
        value = float(raw)
    else:
        shape = (3,) if spec.kind == "vec3" else (3, 3)
        try:
            value = np.asarray(raw, dtype=float)
        except (TypeError, ValueError):
            _fail(path, key, f"must be a {'3-vector' if shape == (3,) else '3x3 matrix'} of numbers")
        if value.shape != shape or any(isinstance(x, bool) for x in np.ravel(np.asarray(raw, dtype=object))):
            _fail(path, key, f"must have shape {shape}, got {value.shape}")
    arr = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(arr)):
        _fail(path, key, "must be finite")
    if spec.lo is not None and np.any(arr < spec.lo) or spec.hi is not None and np.any(arr > spec.hi):
        _fail(path, key, f"out of range [{spec.lo}, {spec.hi}]: {raw}")
    return value


def validate(data: dict, schema: dict, path, prefix: str = "") -> dict:
    """Checked copy of ``data`` with defaults filled in; ``InputError`` on the first problem."""
    out: dict = {}
    for key in data:
        if key not in schema:
            _fail(path, prefix + key, f"unknown key (expected one of {', '.join(schema)})")
    for key, spec in schema.items():
        dotted = prefix + key
        if isinstance(spec, Spec):
            if key in data:
                out[key] = _value(path, dotted, spec, data[key])
            elif spec.default is not None:
                out[key] = _value(path, dotted, spec, spec.default)
            else:
                _fail(path, dotted, "missing")
        elif isinstance(spec, list):
            items = data.get(key, [])
            if not isinstance(items, list) or not all(isinstance(i, dict) for i in items):
                _fail(path, dotted, "must be an array of tables ([[" + dotted + "]])")
            out[key] = [validate(item, spec[0], path, f"{dotted}[{i}].") for i, item in enumerate(items)]
        else:
            if key not in data:
                if dotted in OPTIONAL_TABLES:
                    out[key] = None
                    continue
                _fail(path, dotted, "missing table")
            if not isinstance(data[key], dict):
                _fail(path, dotted, "must be a table")
            out[key] = validate(data[key], spec, path, dotted + ".")
    return out


MAX_EXTENDS_DEPTH = 8


def _merge(base: dict, variant: dict) -> dict:
    out = dict(base)
    for key, value in variant.items():
        old = out.get(key)
        if isinstance(old, dict) and isinstance(value, dict):
            out[key] = _merge(old, value)
        elif (isinstance(old, list) and isinstance(value, list) and old and value
              and all(isinstance(i, dict) for i in old + value)):
            out[key] = old + value  # arrays of tables: the variant adds objects
        else:
            out[key] = value
    return out


def merged_lab_data(path: str | os.PathLike, _chain: tuple = ()) -> dict:
    """The raw TOML of a lab file with its ``extends`` chain resolved (see the module docstring)."""
    data = load_toml(path)
    if "extends" not in data:
        return data
    base = data.pop("extends")
    if not isinstance(base, str):
        _fail(path, "extends", f"must be a string (a lab TOML path), got {type(base).__name__}")
    if "name" not in data:
        _fail(path, "name", "missing (a variant must name itself, not reuse its base's name)")
    base_path = (Path(path).parent / base).resolve()
    chain = _chain + (Path(path).resolve(),)
    if base_path in chain or len(chain) > MAX_EXTENDS_DEPTH:
        _fail(path, "extends", f"{base} extends itself (a cycle through {', '.join(p.name for p in chain)})")
    if not base_path.is_file():
        _fail(path, "extends", f"no such lab file: {base_path}")
    return _merge(merged_lab_data(base_path, chain), data)


def load_lab_config(path: str | os.PathLike) -> dict:
    """Parse and validate a lab TOML file (and the file it ``extends``); cross-field checks too
    (ranges ordered, volume non-empty)."""
    data = merged_lab_data(path)
    cfg = validate(data, SCHEMA, path)
    if cfg["transmitter"] is None:
        cfg["transmitter"] = {"coil_matrix": np.eye(3)}
    for table in ("operator", "survey"):
        if cfg[table]["min_range_m"] >= cfg[table]["max_range_m"]:
            _fail(path, f"{table}.min_range_m", "must be less than max_range_m")
    if np.any(cfg["volume"]["min_m"] >= cfg["volume"]["max_m"]):
        _fail(path, "volume.min_m", "must be below volume.max_m on every axis")
    if cfg["faro"]["min_reach_m"] >= cfg["faro"]["reach_m"]:
        _fail(path, "faro.min_reach_m", "must be less than faro.reach_m")
    for key in ("transmitter.coil_matrix", "receiver.coil_matrix"):
        table, name = key.split(".")
        if np.linalg.det(cfg[table][name]) <= 0.1:
            _fail(path, key, "must be a near-identity coil matrix with positive determinant")
    return cfg
