import re
from pathlib import Path

import pytest

from arreg.calib.errors import InputError
from arreg.tracking.resources import lab_path
from arreg.tracking.sim.lab import Lab

UNC = lab_path("unc-lab").read_text()


def _lab_file(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "bad-lab.toml"
    path.write_text(text)
    return path


def _edit(pattern: str, replacement: str) -> str:
    text, n = re.subn(pattern, replacement, UNC, count=1, flags=re.M)
    assert n == 1, pattern
    return text


@pytest.mark.parametrize("text, key, reason", [
    (_edit(r"^measurement_rate_hz = .*$", "measurement_rate_hz = 103.3\nmeasurment_rate = 1"),
     "device.measurment_rate", "unknown key"),
    (_edit(r"^field_noise = .*$", 'field_noise = "low"'), "receiver.field_noise", "must be a number"),
    (_edit(r"^measurement_rate_hz = .*$", "measurement_rate_hz = 1000.0"), "device.measurement_rate_hz", "out of range"),
    (_edit(r"^hemisphere = .*$", 'hemisphere = "sideways"'), "device.hemisphere", "must be one of"),
    (_edit(r"^serial = .*$", ""), "receiver.serial", "missing"),
    (_edit(r"^base_position_m = .*$", "base_position_m = [0.2, -0.1]"), "faro.base_position_m", "shape"),
    (_edit(r"^segments = 16$", "segments = 3.5"), "conduit[0].segments", "must be an integer"),
    (_edit(r"^polarizability_m3 = 8.0e-3$", "polarizability_m3 = 8.0e-3\ncolour = 1"), "crt[0].colour", "unknown key"),
    (_edit(r"^min_range_m = 0.3$", "min_range_m = 3.0"), "operator.min_range_m", "less than"),
    (_edit(r"^(coil_matrix = \[\[1.0331)", r"coil_matrix = [[-1.0331"), "receiver.coil_matrix", "positive determinant"),
])
def test_bad_values_name_the_file_and_key(tmp_path, text, key, reason):
    path = _lab_file(tmp_path, text)
    with pytest.raises(InputError, match=re.escape(key)) as info:
        Lab.from_toml(path)
    message = str(info.value)
    assert str(path) in message and reason in message and "\n" not in message


def test_toml_syntax_error_names_the_file(tmp_path):
    path = _lab_file(tmp_path, UNC + "\n[device\n")
    with pytest.raises(InputError, match="invalid TOML"):
        Lab.from_toml(path)


def test_missing_file(tmp_path):
    with pytest.raises(InputError, match="cannot open"):
        Lab.from_toml(tmp_path / "nope.toml")


def test_optional_tables_may_be_left_out(tmp_path):
    text = re.sub(r"^\[floor\]\n(.*\n)*?(?=\n)", "", UNC, count=1, flags=re.M)
    lab = Lab.from_toml(_lab_file(tmp_path, text))
    assert not any(type(d).__name__ == "FloorImage" for d in lab.distorters)


@pytest.mark.parametrize("name", ["unc-lab", "unc-lab-receiver-b", "outdoors", "undistorted"])
def test_shipped_labs_load(name):
    lab = Lab.from_toml(lab_path(name))
    assert lab.name == name and lab.path.name == f"{name}.toml"
