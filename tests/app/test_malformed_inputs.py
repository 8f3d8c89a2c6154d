"""A table of malformed input files, each through the real CLI command that reads it.

Every case is generated here from a valid file (made by arreg's own writers or the simulator)
and must give: a non-zero exit, exactly one stderr line ``arreg: error: <file>: <where>: <reason>``
naming the file and the line / field / byte, no traceback, and no output left behind — neither
the target nor a temporary sibling — also when the target already existed (it stays as it was).
Each command is first run on the valid files (the *controls*), so a case cannot pass because the
command fails for some other reason.
"""
from __future__ import annotations

import importlib
import io
import json
import re
import shutil
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
import pytest

from arreg.app.cli import main
from arreg.calib import rotations as rot
from arreg.calib.pose_json import pose_to_json
from arreg.calib.auxiliary import AuxiliaryTransforms
from arreg.calib.correction import model_file
from arreg.calib.importers import save_auxiliary, write_unc
from arreg.calib.importers.ndi import PORT_FIELDS
from arreg.tracking.camera.model import CameraModel, save_camera
from arreg.tracking.landmarks.layout import DEFAULT_FIXTURE
from arreg.tracking.resources import lab_path

SENTINEL = b"previous output, must survive\n"


# --- the valid files every case starts from -------------------------------------------------------

@pytest.fixture(scope="module")
def valid(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("valid")
    rng = np.random.default_rng(8)
    f = {"csv": d / "samples.csv", "model": d / "model.npz", "unc": d / "track.unc", "aux": d / "aux.json",
         "ndi": d / "ndi.tsv", "camera": d / "camera.json", "lab": d / "lab.toml", "calib": d / "calib",
         "fixture": d / "board.toml"}
    assert main(["sim", "collect", "--samples", "40", "--seed", "3", "-o", str(f["csv"]), "--quiet"]) == 0
    assert main(["lut", "build", str(f["csv"]), "-o", str(f["model"]), "--resolution", "0.2"]) == 0
    s = 4
    write_unc(f["unc"], rng.uniform(-1, 1, (s, 11, 3)), rot.normalize(rng.normal(size=(s, 11, 4))),
              rng.uniform(-1, 1, (s, 3, 3)), rot.normalize(rng.normal(size=(s, 3, 4))), np.arange(s) * 0.5)
    save_auxiliary(f["aux"], AuxiliaryTransforms.identity())
    f["ndi"].write_text(_ndi_text(rng, 5))
    camera = CameraModel(np.array([[500.0, 0, 320], [0, 500, 240], [0, 0, 1]]), np.zeros(5), 640, 480)
    save_camera(f["camera"], camera)
    f["calib"].mkdir()
    save_camera(f["calib"] / "camera.json", camera)
    eye = pose_to_json(np.eye(4))
    (f["calib"] / "head_camera.json").write_text(json.dumps({"cam2receiver": eye, "board2transmitter": eye}))
    shutil.copy(lab_path("unc-lab"), f["lab"])
    shutil.copy(DEFAULT_FIXTURE, f["fixture"])
    return f


def _ndi_text(rng, n: int) -> str:
    header = "\t".join(["Tools"] + (["Port No."] + list(PORT_FIELDS)) * 2)
    rows = [header]
    for i in range(n):
        cells = ["2"]
        for port in (1, 2):
            q = rot.normalize(rng.normal(size=4))
            cells += [str(port), str(i), "1", "OK", *map(repr, q.tolist()),
                      *map(repr, rng.uniform(-400, 400, 3).tolist()), "0.1"]
        rows.append("\t".join(cells))
    return "\n".join(rows) + "\n"


def _empty_video(folder: Path) -> Path:
    video = folder / "undecodable-video.mkv"
    video.touch()
    return video


# --- how each kind of file reaches the CLI -------------------------------------------------------

COMMANDS: dict[str, Callable[[dict, str, str], list[str]]] = {
    "csv": lambda v, i, o: ["lut", "apply", str(v["model"]), i, "-o", o],
    "csv-build": lambda v, i, o: ["lut", "build", i, "-o", o],
    "unc": lambda v, i, o: ["import", "unc", i, "--aux", str(v["aux"]), "-o", o],
    "ndi": lambda v, i, o: ["import", "ndi", i, "-o", o],
    "model": lambda v, i, o: ["lut", "apply", i, str(v["csv"]), "-o", o],
    "aux": lambda v, i, o: ["import", "unc", str(v["unc"]), "--aux", i, "-o", o],
    # the camera is read before the lab: a missing lab after a valid camera proves the camera passed
    "camera": lambda v, i, o: ["calibrate", "head-camera", "--simulate", "--camera", i, "--stations", "3",
                               "--lab", str(Path(i).parent / "no-such-lab.toml"), "-o", o],
    # head_camera.json (cam2receiver) is read before the video is decoded: an undecodable (empty) video
    # proves it passed (a missing one is refused before the calibration is read)
    "head-camera": lambda v, i, o: ["run", "--video", str(_empty_video(Path(i).parent)), "--tracker-log",
                                    str(v["csv"]), "--calib", str(Path(i).parent), "--out", o, "--quiet"],
    "lab": lambda v, i, o: ["sim", "collect", "--lab", i, "--samples", "2", "-o", o, "--quiet"],
    # the fixture is read before the image folder: a missing folder proves the fixture passed
    "fixture": lambda v, i, o: ["calibrate", "camera", "--images", str(Path(i).parent / "no-such-images"),
                                "--fixture", i, "-o", o],
}
SOURCE = {"csv": "csv", "csv-build": "csv", "unc": "unc", "ndi": "ndi", "model": "model", "aux": "aux",
          "camera": "camera", "head-camera": "calib", "lab": "lab", "fixture": "fixture"}
OUTPUT = {"csv-build": "model.npz", "model": "corrected.csv", "csv": "corrected.csv", "camera": "head_camera.json",
          "head-camera": "run", "fixture": "camera.json"}


def _run(argv: list[str], capsys) -> tuple[int, str, str]:
    capsys.readouterr()
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


def _place(valid: dict, kind: str, dest: Path) -> Path:
    """A copy of the valid input of ``kind`` in ``dest``; returns the file the case corrupts."""
    src = valid[SOURCE[kind]]
    if kind == "head-camera":
        shutil.copytree(src, dest / "calib")
        return dest / "calib" / "head_camera.json"
    target = dest / src.name
    shutil.copy(src, target)
    return target


CONTROL_ERRORS = {"camera": "no-such-lab.toml", "head-camera": "undecodable-video.mkv", "fixture": "no-such-images"}


@pytest.mark.parametrize("kind", sorted(COMMANDS))
def test_controls_accept_the_valid_files(kind, valid, tmp_path, capsys):
    src = _place(valid, kind, tmp_path)
    out = tmp_path / "out" / OUTPUT.get(kind, "out.csv")
    out.parent.mkdir()  # an output file's folder must exist (commands/outputs.py), as with cp
    code, _, err = _run(COMMANDS[kind](valid, str(src), str(out)), capsys)
    if kind in CONTROL_ERRORS:
        assert code == 2 and CONTROL_ERRORS[kind] in err and src.name not in err, err
    else:
        assert code == 0, err
        assert out.exists()


# --- the malformed cases ---------------------------------------------------------------------------

@dataclass(frozen=True)
class Case:
    id: str
    kind: str
    corrupt: Callable[[Path], None]  # rewrites the copied valid file in place
    where: str  # regex the location part of the message must match
    known_failure: str | None = None  # a reader another engineer owns still gets this wrong


def _text(fn):
    def corrupt(path: Path) -> None:
        path.write_text(fn(path.read_text(encoding="utf-8")), encoding="utf-8")
    return corrupt


def _lines(fn):
    def corrupt(path: Path) -> None:
        lines = path.read_text(encoding="utf-8").splitlines(keepends=True)
        path.write_text("".join(fn(lines)), encoding="utf-8")
    return corrupt


def _csv_row(index: int = 0) -> Callable:
    """Edit data row ``index`` of an interchange CSV as a list of fields."""
    def wrap(edit):
        def fn(lines):
            rows = [i for i, line in enumerate(lines) if line[:1].isdigit()]
            cells = lines[rows[index]].rstrip("\n").split(",")
            lines[rows[index]] = ",".join(edit(cells)) + "\n"
            return lines
        return _lines(fn)
    return wrap


def _set(col: int, value: str) -> Callable:
    return lambda cells: cells[:col] + [value] + cells[col + 1:]


def _csv_header(lines):
    i = next(i for i, line in enumerate(lines) if line.startswith("sample,"))
    lines[i] = lines[i].replace("qw", "w")
    return lines


def _csv_interleave(lines):
    # sample 0's rows again after sample 1's: two sessions pasted together, ambiguous ids
    rows = [line for line in lines if line.startswith("0,")]
    return lines + rows


def _bytes(fn):
    def corrupt(path: Path) -> None:
        path.write_bytes(fn(path.read_bytes()))
    return corrupt


def _unc_values(fn):
    def corrupt(path: Path) -> None:
        v = np.frombuffer(path.read_bytes(), dtype=">f8").copy()
        fn(v)
        path.write_bytes(v.tobytes())
    return corrupt


def _npz(fn, rehash: bool = True):
    """Rewrite a model file through ``fn(header, arrays)``; with ``rehash`` the checksums are made
    consistent, so the reader must catch the problem itself, not by a checksum mismatch."""
    def corrupt(path: Path) -> None:
        with np.load(path, allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in npz.files}
        header = json.loads(arrays.pop("header").tobytes())
        fn(header, arrays)
        if rehash:
            header["sha256"] = {k: model_file.array_digest(a) for k, a in arrays.items()}
        blob = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
        buf = io.BytesIO()
        np.savez_compressed(buf, header=blob, **arrays)
        path.write_bytes(buf.getvalue())
    return corrupt


def _npz_flip_array_byte(path: Path) -> None:
    # an array changed but the header not: a stored (uncompressed) archive so the zip CRC is recomputed
    with np.load(path, allow_pickle=False) as npz:
        arrays = {k: npz[k] for k in npz.files}
    arrays["delta_m"] = arrays["delta_m"].copy()
    arrays["delta_m"].flat[5] += 1e-3
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    path.write_bytes(buf.getvalue())


def _json(fn):
    def corrupt(path: Path) -> None:
        doc = json.loads(path.read_text())
        fn(doc)
        path.write_text(json.dumps(doc))
    return corrupt


def _toml_replace(old_re: str, new: str):
    def fn(text: str) -> str:
        out, n = re.subn(old_re, new, text, count=1, flags=re.M)
        assert n == 1, old_re
        return out
    return _text(fn)


def _ndi_cell(line: int, col: int, value: str | None):
    def fn(lines):
        cells = lines[line].rstrip("\n").split("\t")
        if value is None:
            del cells[col]
        else:
            cells[col] = value
        lines[line] = "\t".join(cells) + "\n"
        return lines
    return _lines(fn)


def _ndi_renumber_truth_port(lines):
    # the second group's Port column (13) says 3 in every row: the truth port 2 is absent
    for i in range(1, len(lines)):
        cells = lines[i].rstrip("\n").split("\t")
        cells[13] = "3"
        lines[i] = "\t".join(cells) + "\n"
    return lines


def _nan_pos(header, arrays):
    arrays["delta_m"] = arrays["delta_m"].copy()
    arrays["delta_m"][1, 2, 3, 0] = np.nan


def _grid_shape(header, arrays):
    header["metadata"]["grid"]["shape"][0] += 1


def _drop_count(header, arrays):
    del arrays["count"]


def _bad_dist(doc):
    doc["dist"] = "none"


LINE = r"line \d+"
CASES = [
    # interchange CSV (arreg lut apply / build)
    Case("csv-truncated-mid-line", "csv", _text(lambda t: t[:t.rstrip("\n").rfind(",") - 4]), LINE),
    Case("csv-truncated-mid-number", "csv", _text(lambda t: t.rstrip("\n")[:-1]), LINE),
    Case("csv-missing-column", "csv", _csv_row(3)(lambda c: c[:-1]), LINE),
    Case("csv-extra-column", "csv", _csv_row(2)(lambda c: c + ["0.5"]), LINE),
    Case("csv-wrong-header", "csv", _lines(_csv_header), LINE),
    Case("csv-nan", "csv", _csv_row(4)(_set(2, "nan")), LINE + ", field x"),
    Case("csv-inf", "csv", _csv_row(5)(_set(7, "-inf")), LINE + ", field qy"),
    Case("csv-non-numeric", "csv", _csv_row(6)(_set(3, "0.3m")), LINE + ", field y"),
    Case("csv-sample-not-integer", "csv", _csv_row(1)(_set(0, "1.5")), LINE + ", field sample"),
    Case("csv-unknown-source", "csv", _csv_row(1)(_set(1, "faro")), LINE + ", field source"),
    Case("csv-zero-quaternion", "csv", _csv_row(7)(lambda c: c[:5] + ["0", "0", "0", "0"]), LINE + ", fields qw"),
    Case("csv-units-hint-mm", "csv", _text(lambda t: "# units: mm\n" + t), r"line 1, units"),
    Case("csv-millimetre-values", "csv", _csv_row(2)(_set(4, "1250.0")), LINE + ", field z"),
    Case("csv-empty", "csv-build", _text(lambda t: ""), r"line 1"),
    Case("csv-comments-only", "csv-build", _lines(lambda ls: [x for x in ls if x.startswith("#")]), r"line \d+"),
    Case("csv-duplicate-sample-id", "csv", _lines(_csv_interleave), LINE + ", field sample"),
    Case("csv-not-utf8", "csv-build", _bytes(lambda b: b[:200] + b"\xff\xfe" + b[200:]), r"byte 200"),
    # UNC MagTrack binary (arreg import unc)
    Case("unc-truncated", "unc", _bytes(lambda b: b[:-100]), r"byte \d+"),
    Case("unc-record-size", "unc", _bytes(lambda b: b + b[:8]), r"byte \d+"),
    Case("unc-not-magtrack", "unc", _bytes(lambda b: (b"sample,source,x,y,z,qw,qx,qy,qz\n" * 99)[:len(b)]),
         r"byte \d+"),
    Case("unc-nan", "unc", _unc_values(lambda v: v.__setitem__(9, np.nan)), r"byte 72, FOB reading 1 field z"),
    Case("unc-quaternion", "unc", _unc_values(lambda v: v.__setitem__(slice(3, 7), 0.9)),
         r"byte 24, FOB reading 0 field qx"),
    Case("unc-millimetres", "unc", _unc_values(lambda v: v.__setitem__(0, 812.5)), r"byte 0, FOB reading 0 field x"),
    Case("unc-huge-value", "unc", _unc_values(lambda v: v.__setitem__(4, 1e308)), r"byte 24, FOB reading 0 field qx"),
    Case("unc-empty", "unc", _bytes(lambda b: b""), r"byte 0"),
    # NDI Track TSV (arreg import ndi)
    Case("ndi-missing-column", "ndi", _ndi_cell(0, 5, None), r"line 1"),
    Case("ndi-row-missing-field", "ndi", _ndi_cell(2, 9, None), r"line 3"),
    Case("ndi-bad-number", "ndi", _ndi_cell(3, 8, "0.2.1"), r"line 4, field Port 1 Qz"),
    Case("ndi-nan", "ndi", _ndi_cell(2, 17, "NaN"), r"line 3, field Port 2 Q0"),
    Case("ndi-missing-port", "ndi", _lines(_ndi_renumber_truth_port), r"lines 2-\d+, field Port"),
    Case("ndi-empty", "ndi", _text(lambda t: ""), r"line 1"),
    # correction model files (arreg lut apply)
    Case("model-truncated", "model", _bytes(lambda b: b[:len(b) // 2]), r"byte \d+"),
    Case("model-not-npz", "model", _bytes(lambda b: b"sample,source\n" + b[:50]), r"byte 0"),
    Case("model-newer-version", "model", _npz(lambda h, a: h.update(version=model_file.VERSION + 1)),
         r"header field version"),
    Case("model-bad-version", "model", _npz(lambda h, a: h.update(version="1")), r"header field version"),
    Case("model-wrong-format", "model", _npz(lambda h, a: h.update(format="something-else")), r"header field format"),
    Case("model-unknown-method", "model", _npz(lambda h, a: h.update(method="spline")), r"header field method"),
    Case("model-wrong-grid", "model", _npz(_grid_shape), r"array delta_m"),
    Case("model-nan-in-table", "model", _npz(_nan_pos), r"array delta_m"),
    Case("model-missing-array", "model", _npz(_drop_count), r"array count"),
    Case("model-array-dropped", "model", _npz(_drop_count, rehash=False), r"array count"),
    Case("model-missing-metadata", "model", _npz(lambda h, a: h.pop("metadata")), r"header field metadata"),
    Case("model-checksum", "model", _npz_flip_array_byte, r"array delta_m"),
    # camera intrinsics JSON (arreg calibrate head-camera --camera)
    Case("camera-invalid-json", "camera", _text(lambda t: t[: len(t) // 2]), r"line \d+, column \d+: not valid JSON"),
    Case("camera-missing-field", "camera", _json(lambda d: d.pop("K")), r"field 'K'"),
    Case("camera-wrong-shape", "camera", _json(lambda d: d.update(K=d["K"][:2])), r"field 'K'"),
    Case("camera-nan", "camera", _text(lambda t: t.replace("500.0", "NaN", 1)), r"field 'K'"),
    Case("camera-bad-dist", "camera", _json(_bad_dist), r"field 'dist'"),
    # head-camera calibration (cam2receiver) read by arreg run --calib
    Case("handeye-invalid-json", "head-camera", _text(lambda t: t.replace("]]", "]", 1)), r"line \d+, column \d+"),
    Case("handeye-missing-field", "head-camera", _json(lambda d: d.pop("cam2receiver")), r"field cam2receiver"),
    Case("handeye-wrong-shape", "head-camera", _json(lambda d: d["cam2receiver"].update(position_m=[0, 0])),
         r"field cam2receiver"),
    Case("handeye-not-orthonormal", "head-camera",
         _json(lambda d: d["cam2receiver"].update(quat_wxyz=[1.2, 0, 0, 0])), r"field cam2receiver"),
    # auxiliary transforms JSON (receiver2tip, base2transmitter; arreg import unc --aux)
    Case("aux-invalid-json", "aux", _text(lambda t: t.replace(":", "", 1)), r"line \d+, column \d+"),
    Case("aux-missing-field", "aux", _json(lambda d: d.pop("receiver2tip")), r"field receiver2tip"),
    Case("aux-wrong-shape", "aux", _json(lambda d: d["base2transmitter"].update(position_m=[0, 0])),
         r"field base2transmitter.position_m"),
    Case("aux-not-unit-quaternion", "aux", _json(lambda d: d["receiver2tip"].update(quat_wxyz=[2, 0, 0, 0])),
         r"field receiver2tip.quat_wxyz"),
    # lab TOML (arreg sim collect --lab)
    Case("lab-syntax-error", "lab", _toml_replace(r"^solver_iterations = 8", "solver_iterations = = 8"),
         r"line \d+, column \d+"),
    Case("lab-unknown-key", "lab", _toml_replace(r"^solver_iterations = 8", "solver_iteration = 8"),
         r"key device.solver_iteration"),
    Case("lab-wrong-type", "lab", _toml_replace(r"^measurement_rate_hz = [\d.]+", 'measurement_rate_hz = "fast"'),
         r"key device.measurement_rate_hz"),
    Case("lab-out-of-range", "lab", _toml_replace(r"^measurement_rate_hz = [\d.]+", "measurement_rate_hz = 1000.0"),
         r"key device.measurement_rate_hz"),
    Case("lab-missing-key", "lab", _toml_replace(r"^measurement_rate_hz = [\d.]+\n", ""),
         r"key device.measurement_rate_hz"),
    Case("lab-truncated", "lab", _text(lambda t: t + "extra = [1.0,\n"), r"line \d+, end of file"),
    Case("lab-nan", "lab", _toml_replace(r"^measurement_rate_hz = [\d.]+", "measurement_rate_hz = nan"),
         r"key device.measurement_rate_hz"),
    Case("lab-not-utf8", "lab", _bytes(lambda b: b.replace(b"lower", b"l\xe9wer", 1)), r"byte \d+"),
    # calibration fixture TOML (arreg calibrate camera --fixture)
    Case("fixture-syntax-error", "fixture", _toml_replace(r"^\[tags\]", "[tags"), r"line \d+, column \d+"),
    Case("fixture-not-utf8", "fixture", _bytes(lambda b: b.replace(b"tag36h11", b"tag36h\xb11", 1)), r"byte \d+"),
    Case("fixture-inf", "fixture", _toml_replace(r"^size_m = [\d.]+", "size_m = inf"), r"line \d+: \[tags\] size_m"),
    Case("fixture-missing-section", "fixture", _toml_replace(r"^\[grid\]", "[gridlines]"), r"\[grid\]"),
]

_RESULTS: dict[str, bool] = {}


def _listing(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): (p.read_bytes() if p.is_file() else b"<dir>") for p in sorted(root.rglob("*"))}


@pytest.mark.reliability
@pytest.mark.parametrize("existing", [False, True], ids=["fresh", "existing-output"])
@pytest.mark.parametrize("case", [pytest.param(c, id=c.id, marks=[pytest.mark.xfail(strict=True, reason=c.known_failure)]
                                               if c.known_failure else []) for c in CASES])
def test_malformed_input_is_rejected_cleanly(case, existing, valid, tmp_path, capsys):
    (tmp_path / "in").mkdir()
    bad = _place(valid, case.kind, tmp_path / "in")
    case.corrupt(bad)
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    target = out_dir / OUTPUT.get(case.kind, "out.csv")
    if existing:
        if case.kind == "head-camera":
            target.mkdir()
            (target / "registration.json").write_bytes(SENTINEL)
        else:
            target.write_bytes(SENTINEL)
    before = _listing(out_dir)
    code, stdout, err = _run(COMMANDS[case.kind](valid, str(bad), str(target)), capsys)
    lines = err.splitlines()
    clean = False
    try:
        assert code not in (0, None), f"exit {code}"
        assert "Traceback" not in err
        assert len(lines) == 1, err
        prefix = f"arreg: error: {bad}: "
        assert lines[0].startswith(prefix), lines[0]
        rest = lines[0][len(prefix):]
        assert re.match(case.where, rest), f"location {case.where!r} not at the start of {rest!r}"
        assert ": " in rest, "no reason after the location"
        assert _listing(out_dir) == before, "output directory changed"
        clean = True
    finally:
        _RESULTS[f"{case.id}/{'existing' if existing else 'fresh'}"] = clean


@pytest.mark.reliability
def test_malformed_table_figures(campaign):
    """Runs after the table (file order): records what it measured."""
    if not _RESULTS:
        pytest.skip("run with the table")
    known = {c.id for c in CASES if c.known_failure}
    failures = sorted(k for k, ok in _RESULTS.items() if not ok)
    campaign.record("malformed_inputs", cases=len(CASES), kinds=len({c.kind for c in CASES}), runs=len(_RESULTS),
                    rejected_cleanly=sum(_RESULTS.values()), failures=failures,
                    known_failures=sorted(known))
    assert len(CASES) >= 30
    assert [f for f in failures if f.split("/")[0] not in known] == []


# --- output paths checked before any work (issue 16 part 1): lut, collect, sim, fob, tracker, serve, ----
# --- loop, calibrate, import, board -------------------------------------------------------------------
# Each command is given a wrong output and an input that does not exist (a port, a journal, a lab, a
# recording): the one error line must name the output, which proves the output was checked before the
# input was read, a device opened or anything simulated. Targets are made under out/ by OUTPUT_SPOTS.

MISSING = "/no/such/input"  # any input a command would read or open first if it checked the output late
OUTPUT_COMMANDS_A: dict[str, tuple[str, Callable[[dict, str], list[str]]]] = {
    # name: (the output's file name, argv)
    "lut build": ("model.npz", lambda v, o: ["lut", "build", MISSING + ".csv", "-o", o]),
    "lut apply": ("corrected.csv", lambda v, o: ["lut", "apply", str(v["model"]), MISSING + ".csv", "-o", o]),
    "lut volume": ("bound.nrrd", lambda v, o: ["lut", "volume", MISSING + ".npz", "-o", o]),
    "lut volume --labels": ("labels.nrrd", lambda v, o: ["lut", "volume", MISSING + ".npz", "-o",
                                                         str(Path(v["csv"]).parent / "bound.nrrd"), "--labels", o]),
    "collect": ("journal.sqlite", lambda v, o: ["collect", "--journal", o, "--port", MISSING, "--samples", "3",
                                                "--quiet"]),
    "collect export": ("samples.csv", lambda v, o: ["collect", "export", MISSING + ".sqlite", "-o", o]),
    "sim collect": ("session.csv", lambda v, o: ["sim", "collect", "--lab", MISSING + ".toml", "--samples", "100000",
                                                 "-o", o, "--quiet"]),
    "fob record": ("fob.log", lambda v, o: ["fob", "record", "--port", MISSING, "-o", o]),
    "tracker record": ("tracker.log", lambda v, o: ["tracker", "record", "--port", MISSING, "-o", o]),
    "serve --fob-link": ("fob-link", lambda v, o: ["serve", "--port", MISSING, "--model", MISSING + ".npz",
                                                   "--fob-link", o]),
    "loop calibrate": ("aux.json", lambda v, o: ["loop", "calibrate", MISSING + ".sqlite", "-o", o]),
    "calibrate camera": ("camera.json", lambda v, o: ["calibrate", "camera", "--images", MISSING, "-o", o]),
    "calibrate head-camera": ("head_camera.json", lambda v, o: ["calibrate", "head-camera", "--simulate", "--camera",
                                                                MISSING + ".json", "-o", o]),
    "import unc": ("unc.csv", lambda v, o: ["import", "unc", MISSING + ".unc", "--aux", str(v["aux"]), "-o", o]),
    "import ndi": ("ndi.csv", lambda v, o: ["import", "ndi", MISSING + ".tsv", "-o", o]),
    "board print": ("board.pdf", lambda v, o: ["board", "print", "--fixture", MISSING + ".toml", "-o", o]),
}
# folder outputs: an existing folder is fine (a missing one, and its parents, are made)
OUTPUT_FOLDER_COMMANDS_A: dict[str, tuple[str, Callable[[dict, str], list[str]]]] = {
    "collect plan": ("plan", lambda v, o: ["collect", "plan", "--lab", MISSING + ".toml", "--samples", "3", "-o", o]),
}


def _output_spot(out_dir: Path, spot: str, name: str) -> tuple[Path, str]:
    """A wrong output of kind ``spot`` under ``out_dir``, and the reason the error must give."""
    if spot == "existing-folder":
        (out_dir / name).mkdir()
        (out_dir / name / "inside.txt").write_bytes(SENTINEL)
        return out_dir / name, "is a folder"
    if spot == "existing-file":
        (out_dir / name).write_bytes(SENTINEL)
        return out_dir / name, "is a file"
    if spot == "under-a-file":
        (out_dir / "plain.csv").write_bytes(SENTINEL)
        return out_dir / "plain.csv" / name, "is a file, not a folder"
    assert spot == "missing-parent"
    return out_dir / "no-such-folder" / name, "does not exist"


def _assert_refused_output(code, err, target: Path, reason: str, out_dir: Path, before) -> None:
    assert code == 2, f"exit {code}: {err}"
    assert "Traceback" not in err
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"arreg: error: {target}: ") and reason in lines[0], lines[0]
    assert MISSING not in lines[0], "the input was read before the output was checked"
    assert _listing(out_dir) == before, "output directory changed"


@pytest.mark.parametrize("spot", ["existing-folder", "under-a-file", "missing-parent"])
@pytest.mark.parametrize("command", sorted(OUTPUT_COMMANDS_A))
def test_wrong_output_file_is_refused_before_work(command, spot, valid, tmp_path, capsys):
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    name, argv = OUTPUT_COMMANDS_A[command]
    target, reason = _output_spot(out_dir, spot, name)
    if command == "serve --fob-link" and spot == "existing-folder":
        reason = "is a directory"  # the pty link's own check: a stale link is replaced, anything else refused
    before = _listing(out_dir)
    code, _, err = _run(argv(valid, str(target)), capsys)
    _assert_refused_output(code, err, target, reason, out_dir, before)


@pytest.mark.parametrize("spot", ["existing-file", "under-a-file"])
@pytest.mark.parametrize("command", sorted(OUTPUT_FOLDER_COMMANDS_A))
def test_wrong_output_folder_is_refused_before_work(command, spot, valid, tmp_path, capsys):
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    name, argv = OUTPUT_FOLDER_COMMANDS_A[command]
    target, reason = _output_spot(out_dir, spot, name)
    before = _listing(out_dir)
    code, _, err = _run(argv(valid, str(target)), capsys)
    _assert_refused_output(code, err, target, reason, out_dir, before)


def test_a_failed_plan_leaves_no_empty_folder(tmp_path, capsys):
    target = tmp_path / "runs" / "plan"
    code, _, err = _run(["collect", "plan", "--lab", str(tmp_path / "no-such-lab.toml"), "--samples", "3",
                         "-o", str(target)], capsys)
    assert code == 2 and "no-such-lab.toml" in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "runs").exists()


@pytest.mark.parametrize("argv, work", [
    (["fob", "record", "--port", "sim://unc-lab", "--count", "5"], "arreg.tracking.fob.detect.open_detected"),
    (["tracker", "record", "--port", "sim://unc-lab", "--count", "5"], "arreg.tracking.tracker_port.open_tracker"),
    (["collect", "--samples", "3", "--quiet", "--journal"], "arreg.app.collection.run.run_collection"),
    (["sim", "collect", "--samples", "100000", "--quiet"], "arreg.app.simulated_lab.session_csv.collect_session_csv"),
], ids=["fob record", "tracker record", "collect", "sim collect"])
def test_a_wrong_output_starts_nothing(argv, work, tmp_path, capsys, monkeypatch):
    """With valid inputs: the device is never opened, the session never simulated."""
    import importlib

    module, name = work.rsplit(".", 1)

    def started(*args, **kwargs):
        raise AssertionError(f"{work} was called despite a wrong output")
    monkeypatch.setattr(importlib.import_module(module), name, started)
    (tmp_path / "taken").mkdir()
    target = tmp_path / "taken"
    argv = argv + [str(target)] if argv[-1] == "--journal" else argv + ["-o", str(target)]
    code, _, err = _run(argv, capsys)
    assert code == 2 and err == f"arreg: error: {target}: is a folder; a file name is wanted here\n", err
    assert list(target.iterdir()) == []


def test_an_existing_journal_is_refused_before_the_session_starts(tmp_path, capsys, monkeypatch):
    journal = tmp_path / "j.sqlite"
    journal.write_bytes(SENTINEL)
    code, _, err = _run(["collect", "--journal", str(journal), "--port", MISSING, "--samples", "3"], capsys)
    assert code == 2 and err.startswith(f"arreg: error: {journal}: journal already exists"), err
    assert journal.read_bytes() == SENTINEL


# --- output paths checked before any work (issue 16 part 1): run, demo, report, capture, orientation,
# emulate fob. Each case gives a bad output path to a command whose work function is replaced by one
# that fails the test if called: one stderr line naming the path, exit 2, nothing written, nothing
# started. The controls give a good path and must reach the work function.

class _WorkStarted(Exception):
    """Raised by a work function the command should never have reached."""


def _refuse_work(*args, **kwargs):
    raise _WorkStarted


# command -> (module, function the command calls to do its work, argv for an output path)
WRITERS: dict[str, tuple[str, str, Callable[[str], list[str]]]] = {
    "run": ("arreg.app.pipeline.run", "run_pipeline", lambda o: ["run", "--out", o, "--frames", "2", "--quiet"]),
    "demo": ("arreg.app.demo", "run_demo", lambda o: ["demo", "--quick", "--out", o, "--quiet"]),
    "report": ("arreg.app.report.build", "build_report", lambda o: ["report", o, "--quiet"]),
    "capture": ("arreg.app.capture.session", "capture_session",
                lambda o: ["capture", "--camera", "0", "--port", "sim://unc-lab", "-o", o, "--quiet"]),
    "orientation-study": ("arreg.app.studies.orientation_results", "sweep_positions",
                          lambda o: ["orientation", "study", "--per-axis", "1", "--out", o]),
    "orientation-budget": ("arreg.app.studies.orientation_results", "sample_budget",
                           lambda o: ["orientation", "budget", "--budgets", "10", "--out", o, "--quiet"]),
    "emulate-fob": ("arreg.tracking.fob.serve", "serve_fob", lambda o: ["emulate", "fob", "--link", o]),
}


def _file(root: Path) -> Path:
    (root / "a-file").write_bytes(SENTINEL)
    return root / "a-file"


def _folder(root: Path) -> Path:
    (root / "a-folder").mkdir()
    return root / "a-folder"


def _not_empty(root: Path) -> tuple[Path, Path]:
    folder = _folder(root)
    _file(folder)
    return folder, folder


def _report_html_is_a_folder(root: Path) -> tuple[Path, Path]:
    run = _folder(root)
    (run / "report.html").mkdir()
    return run, run / "report.html"


def _summary_is_a_folder(root: Path) -> tuple[Path, Path]:
    out = _folder(root)
    (out / "registration.json").mkdir()
    return out, out / "registration.json"


# layout -> a function making it under a root: (the path given, the path the message names)
BAD_OUTPUTS: dict[str, Callable[[Path], tuple[Path, Path]]] = {
    "is-a-file": lambda r: (_file(r),) * 2,
    "is-a-folder": lambda r: (_folder(r),) * 2,
    "under-a-file": lambda r: (_file(r) / "out",) * 2,
    "missing-parent": lambda r: (r / "no-such-folder" / "out",) * 2,
    "not-empty": _not_empty,
    "report-html-is-a-folder": _report_html_is_a_folder,
    "summary-is-a-folder": _summary_is_a_folder,
}
OUTPUT_CASES = [  # (command, layout): a folder output may be new with new parents (but capture's); a file's may not
    *[(c, k) for c in ("run", "demo", "orientation-study", "orientation-budget") for k in ("is-a-file", "under-a-file")],
    ("run", "summary-is-a-folder"),
    *[("capture", k) for k in ("is-a-file", "under-a-file", "missing-parent", "not-empty")],
    *[("report", k) for k in ("is-a-file", "under-a-file", "report-html-is-a-folder")],
    *[("emulate-fob", k) for k in ("is-a-file", "is-a-folder", "under-a-file", "missing-parent")],
]


@pytest.mark.parametrize("command", sorted(WRITERS))
def test_output_controls_reach_the_work(command, tmp_path, monkeypatch, capsys):
    module, name, argv = WRITERS[command]
    monkeypatch.setattr(importlib.import_module(module), name, _refuse_work)
    good = tmp_path / "fresh"
    if command == "report":
        good.mkdir()
    with pytest.raises(_WorkStarted):
        main(argv(str(good)))
    assert good.exists() == (command == "report"), "a failed command left its output folder behind"


@pytest.mark.parametrize("command,layout", OUTPUT_CASES, ids=[f"{c}-{k}" for c, k in OUTPUT_CASES])
def test_bad_output_is_one_line_before_any_work(command, layout, tmp_path, monkeypatch, capsys):
    module, name, argv = WRITERS[command]
    monkeypatch.setattr(importlib.import_module(module), name, _refuse_work)
    given, named = BAD_OUTPUTS[layout](tmp_path)
    before = _listing(tmp_path)
    code, _, err = _run(argv(str(given)), capsys)  # _WorkStarted, were the work started, fails the test
    lines = err.splitlines()
    assert code == 2, err
    assert len(lines) == 1 and lines[0].startswith(f"arreg: error: {named}: "), err
    assert "Traceback" not in err
    assert _listing(tmp_path) == before, "something was written"


# --- random corruptions: the same promise for files nobody wrote by hand -------------------------

FUZZ_KINDS = ["csv", "unc", "ndi", "model", "aux", "camera", "lab", "fixture"]  # head-camera: see handeye-invalid-json
TOKENS = [b"nan", b"inf", b"-inf", b"1e999", b"", b"x", b"\x00", b",", b"\t", b"\n", b"\"", b"[", b"}", b"=",
          b"\xff", b"-0", b"1e-320", b"99999999999999999999"]
LOCATION = re.compile(r"(line|lines|byte|field|key|header|array|column)\b|\[")  # [table] key for fixtures


def _mutate(data: bytes, rng) -> tuple[str, bytes]:
    n = len(data)
    op = rng.integers(7)
    i, j = sorted(rng.integers(0, n + 1, 2))
    if op == 0:
        return "truncate", data[:i]
    if op == 1:
        b = bytearray(data)
        b[min(i, n - 1)] ^= 1 << int(rng.integers(8))
        return "bit-flip", bytes(b)
    if op == 2:
        return "garbage", data[:i] + rng.bytes(int(rng.integers(1, 9))) + data[i:]
    if op == 3:
        return "delete", data[:i] + data[j:]
    if op == 4:
        return "duplicate", data[:j] + data[i:j] + data[j:]
    token = TOKENS[int(rng.integers(len(TOKENS)))]
    if op == 5:
        return "token", data[:i] + token + data[i:]
    return "replace", data[:i] + token + data[min(j, i + 12):]


def _fuzz_one(kind, valid, root: Path, rng, capsys) -> tuple[str, str]:
    """Outcome ('accepted', 'rejected' cleanly, 'unclean' or 'exception') and what happened."""
    (root / "in").mkdir(parents=True)
    bad = _place(valid, kind, root / "in")
    op, data = _mutate(bad.read_bytes(), rng)
    bad.write_bytes(data)
    out_dir = root / "out"
    out_dir.mkdir()
    target = out_dir / OUTPUT.get(kind, "out.csv")
    target.write_bytes(SENTINEL)
    before = _listing(out_dir)
    try:
        code, _, err = _run(COMMANDS[kind](valid, str(bad), str(target)), capsys)
    except Exception as exc:  # escaped the CLI: a traceback for the user
        return "exception", f"{kind} {op}: {type(exc).__name__}: {exc}"
    detail = f"{kind} {op}: exit {code}, stderr {err!r}"
    if code == 0 or (kind in CONTROL_ERRORS and CONTROL_ERRORS[kind] in err):
        return "accepted", detail
    lines = err.splitlines()
    prefix = f"arreg: error: {bad}: "
    clean = (code == 2 and "Traceback" not in err and len(lines) == 1 and lines[0].startswith(prefix)
             and LOCATION.match(lines[0][len(prefix):]) and _listing(out_dir) == before)
    return ("rejected" if clean else "unclean"), detail


@pytest.mark.reliability
@pytest.mark.slow
def test_randomly_corrupted_files_are_accepted_or_rejected_cleanly(campaign, valid, tmp_path, capsys):
    """Random truncations, bit flips, garbage, deleted / duplicated spans and odd tokens in every
    kind of file: each run either succeeds or is rejected cleanly (as in the table above)."""
    import time

    n = campaign.size(test=280, full=7000)
    rng = np.random.default_rng(80)
    outcomes = ("accepted", "rejected", "unclean", "exception")
    counts = {k: dict.fromkeys(outcomes, 0) for k in FUZZ_KINDS}
    bad_runs = []
    start = time.perf_counter()
    for c in range(n):
        kind = FUZZ_KINDS[c % len(FUZZ_KINDS)]
        outcome, detail = _fuzz_one(kind, valid, tmp_path / str(c), rng, capsys)
        counts[kind][outcome] += 1
        if outcome in ("unclean", "exception"):
            bad_runs.append(detail)
        shutil.rmtree(tmp_path / str(c))
    totals = {o: sum(v[o] for v in counts.values()) for o in outcomes}
    campaign.record("malformed_input_fuzz", cases=n, escaped_exceptions=totals["exception"],
                    unclean_rejections=totals["unclean"], rejected_cleanly=totals["rejected"],
                    accepted=totals["accepted"], by_kind=counts, first_failures=sorted(bad_runs, key=len)[:5],
                    seconds=round(time.perf_counter() - start, 1))
    assert bad_runs == []
    assert totals["rejected"] > n // 2  # the corruptions do reach the readers
