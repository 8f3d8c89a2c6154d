"""NDI Track TSV exports (Aurora / Polaris) to interchange readings.

Tab-separated; the header has an optional leading ``Tools`` column and then one group of
columns per tool port: ``Port`` (or ``Port No.``), ``Frame, Face, State, Q0, Qx, Qy, Qz,
Tx, Ty, Tz, Error``. ``Q0`` is the scalar part; ``T*`` are millimetres; poses map the tool
into the device's frame. A port whose ``State`` is not ``OK`` (``Missing``, ``Disabled``)
contributes no reading in that row. The *tracker* port gives ``receiver2transmitter``
directly; the *truth* port's ``tool2base`` poses are closed through the auxiliary
transforms (identity when both tools are measured by the same device).
"""
from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from arreg.calib.auxiliary import AuxiliaryTransforms
from arreg.calib.errors import InputError
from arreg.calib.readings_csv import QUAT_NORM_TOLERANCE, Readings

PORT_FIELDS = ("Frame", "Face", "State", "Q0", "Qx", "Qy", "Qz", "Tx", "Ty", "Tz", "Error")
POSE_FIELDS = ("Q0", "Qx", "Qy", "Qz", "Tx", "Ty", "Tz")
MM = 1e-3


def _parse_header(path: Path, cells: list[str]) -> int:
    """Column index of the first port group (1 after a leading ``Tools`` column, else 0)."""
    names = [c.strip() for c in cells]
    start = 1 if names and names[0].lower() == "tools" else 0
    group = 1 + len(PORT_FIELDS)
    body = names[start:]
    if not body or len(body) % group:
        raise InputError(path, "line 1", f"header must be [Tools] then groups of Port,{','.join(PORT_FIELDS)}; "
                                         f"got {len(body)} columns after Tools, not a multiple of {group}")
    for g in range(len(body) // group):
        got = tuple(body[g * group + 1:(g + 1) * group])
        if not body[g * group].lower().startswith("port") or got != PORT_FIELDS:
            raise InputError(path, f"line 1, column {start + g * group + 1}",
                             f"port group {g + 1} must be Port,{','.join(PORT_FIELDS)}")
    return start


def read_ndi_tsv(path: str | os.PathLike, tracker_port: int = 1, truth_port: int = 2,
                 aux: AuxiliaryTransforms | None = None, rows_per_sample: int = 1) -> Readings:
    """Parse an NDI Track TSV export into interchange readings.

    Parameters
    ----------
    tracker_port, truth_port : port numbers (the value in each group's ``Port`` column).
    aux : closes the truth port's poses into the transmitter frame; identity by default.
    rows_per_sample : consecutive data rows grouped into one sample (sample = row index // k).

    Raises
    ------
    InputError
        Bad header, a row with the wrong number of fields, a non-numeric / NaN value, a
        non-unit quaternion, a missing port — naming the line and field.
    """
    path = Path(path)
    aux = aux or AuxiliaryTransforms.identity()
    if rows_per_sample < 1:
        raise ValueError("rows_per_sample must be >= 1")
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        raise InputError(path, None, f"cannot open: {exc.strerror}") from None
    except UnicodeDecodeError as exc:
        raise InputError(path, f"byte {exc.start}", "not UTF-8 text") from None
    if not lines or not lines[0].strip():
        raise InputError(path, "line 1", "empty file: no header")
    start = _parse_header(path, lines[0].split("\t"))
    n_cols = len(lines[0].split("\t"))
    group = 1 + len(PORT_FIELDS)
    rows: dict[str, list] = {"tracker": [], "truth": []}
    wanted = {tracker_port: "tracker", truth_port: "truth"}
    seen_ports: set[int] = set()
    data_row = -1
    for lineno, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        data_row += 1
        cells = line.split("\t")
        if len(cells) != n_cols:
            raise InputError(path, f"line {lineno}", f"expected {n_cols} fields, got {len(cells)}")
        for g in range((n_cols - start) // group):
            base = start + g * group
            port_text = cells[base].strip()
            try:
                port = int(port_text)
            except ValueError:
                raise InputError(path, f"line {lineno}, field Port (column {base + 1})",
                                 f"not a port number: {port_text!r}") from None
            seen_ports.add(port)
            if port not in wanted or cells[base + 3].strip().upper() != "OK":
                continue
            pose = []
            for name in POSE_FIELDS:
                col = base + 1 + PORT_FIELDS.index(name)
                text = cells[col].strip()
                where = f"line {lineno}, field Port {port} {name} (column {col + 1})"
                try:
                    v = float(text)
                except ValueError:
                    raise InputError(path, where, f"not a number: {text!r}") from None
                if not math.isfinite(v):
                    raise InputError(path, where, f"not finite: {text!r}")
                pose.append(v)
            norm = math.sqrt(sum(c * c for c in pose[:4]))
            if abs(norm - 1.0) > QUAT_NORM_TOLERANCE:
                raise InputError(path, f"line {lineno}, fields Port {port} Q0..Qz",
                                 f"quaternion norm {norm:.6f} is not 1 (tolerance 1e-3)")
            rows[wanted[port]].append([data_row // rows_per_sample, *[c * MM for c in pose[4:]], *pose[:4]])
    for port, source in wanted.items():
        if port not in seen_ports:
            raise InputError(path, f"lines 2-{len(lines)}, field Port",
                             f"{source} port {port} not in file (ports: "
                             f"{', '.join(map(str, sorted(seen_ports))) or 'none'})")
    tracker = np.asarray(rows["tracker"], dtype=float).reshape(-1, 8)
    truth = np.asarray(rows["truth"], dtype=float).reshape(-1, 8)
    truth_pos, truth_quat = aux.receiver2transmitter_pq(truth[:, 1:4], truth[:, 4:])
    # Keep only samples that have both a tracker and a truth reading (a Missing port drops one).
    both = np.intersect1d(tracker[:, 0], truth[:, 0])
    keep_t, keep_g = np.isin(tracker[:, 0], both), np.isin(truth[:, 0], both)
    dropped = len(np.union1d(tracker[:, 0], truth[:, 0])) - len(both)
    out = Readings(np.concatenate([tracker[keep_t, 0], truth[keep_g, 0]]).astype(np.int64),
                   np.array(["tracker"] * int(keep_t.sum()) + ["truth"] * int(keep_g.sum())),
                   np.concatenate([tracker[keep_t, 1:4], truth_pos[keep_g]]),
                   np.concatenate([tracker[keep_t, 4:], truth_quat[keep_g]]),
                   [f"imported from NDI Track TSV {path.name}: tracker port {tracker_port}, truth port {truth_port}, "
                    f"{rows_per_sample} rows per sample, {len(both)} samples, {dropped} dropped (a port not OK)"])
    return out.subset(np.argsort(out.sample, kind="stable"))
