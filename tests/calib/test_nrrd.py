"""The NRRD writer: a header 3D Slicer and pynrrd read, voxels in NRRD's order (first index fastest)."""
import numpy as np
import pytest

from arreg.calib.nrrd import nrrd_header, write_nrrd


def parse_nrrd(path):
    """A strict little reader of what :func:`write_nrrd` writes: (fields, key/values, comments, raw bytes)."""
    blob = path.read_bytes()
    head, sep, raw = blob.partition(b"\n\n")
    assert sep, "no blank line ends the header"
    lines = head.decode("ascii").split("\n")
    assert lines[0] == "NRRD0004"
    fields, keys, comments = {}, {}, []
    for line in lines[1:]:
        if line.startswith("#"):
            comments.append(line[1:].strip())
        elif ":=" in line:
            k, v = line.split(":=", 1)
            keys[k] = v
        else:
            k, v = line.split(": ", 1)
            fields[k] = v
    return fields, keys, comments, raw


def vectors(text):
    return np.array([[float(x) for x in part.strip("()").split(",")] for part in text.split()])


def test_header_fields_and_voxel_order(tmp_path):
    volume = np.arange(2 * 3 * 4, dtype=np.float32).reshape(2, 3, 4)
    write_nrrd(tmp_path / "v.nrrd", volume, (-10.0, 20.5, 3.0), np.diag([5.0, 5.0, 5.0]),
               fields={"arreg_quantity": "bound (mm)"}, comments=["made by a test"])
    fields, keys, comments, raw = parse_nrrd(tmp_path / "v.nrrd")
    assert fields["type"] == "float" and fields["dimension"] == "3" and fields["endian"] == "little"
    assert fields["space"] == "right-anterior-superior" and fields["encoding"] == "raw"
    assert fields["sizes"] == "2 3 4" and fields["kinds"] == "domain domain domain"
    np.testing.assert_array_equal(vectors(fields["space directions"]), np.diag([5.0, 5.0, 5.0]))
    np.testing.assert_array_equal(vectors(fields["space origin"])[0], [-10.0, 20.5, 3.0])
    assert fields["space units"] == '"mm" "mm" "mm"'
    assert keys == {"arreg_quantity": "bound (mm)"} and comments == ["made by a test"]
    flat = np.frombuffer(raw, dtype="<f4")
    assert len(flat) == volume.size
    for i, j, k in [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 2, 3)]:
        assert flat[i + 2 * (j + 3 * k)] == volume[i, j, k]  # first index fastest


def test_uint8_and_big_endian_input_written_little_endian(tmp_path):
    labels = np.array([[[0, 1], [2, 3]], [[4, 0], [1, 2]]], dtype=np.uint8)
    write_nrrd(tmp_path / "l.nrrd", labels, (0, 0, 0), np.eye(3))
    fields, _, _, raw = parse_nrrd(tmp_path / "l.nrrd")
    assert fields["type"] == "uchar" and raw == labels.tobytes(order="F")
    big = np.arange(8, dtype=">f4").reshape(2, 2, 2)
    write_nrrd(tmp_path / "b.nrrd", big, (0, 0, 0), np.eye(3))
    fields, _, _, raw = parse_nrrd(tmp_path / "b.nrrd")
    assert fields["type"] == "float"
    np.testing.assert_array_equal(np.frombuffer(raw, "<f4"), big.astype("<f4").ravel(order="F"))


def test_pynrrd_reads_it_back(tmp_path):
    nrrd = pytest.importorskip("nrrd")
    volume = np.random.default_rng(0).random((3, 4, 5)).astype(np.float32)
    volume[0, 1, 2] = np.nan
    directions = np.diag([20.0, 20.0, 20.0])
    write_nrrd(tmp_path / "v.nrrd", volume, (-100.0, 0.0, 50.0), directions, fields={"arreg_method": "lut"})
    data, header = nrrd.read(str(tmp_path / "v.nrrd"))
    np.testing.assert_array_equal(data, volume)  # NaN in the same place too
    assert header["space"] == "right-anterior-superior"
    np.testing.assert_array_equal(header["space directions"], directions)
    np.testing.assert_array_equal(header["space origin"], [-100.0, 0.0, 50.0])
    assert header["arreg_method"] == "lut"


@pytest.mark.parametrize("kwargs, message", [
    ({"volume": np.zeros((2, 2))}, "3D volume"),
    ({"volume": np.zeros((2, 2, 2), complex)}, "unsupported voxel type"),
    ({"directions_mm": np.zeros((3, 3))}, "independent"),
    ({"origin_mm": (0, np.nan, 0)}, "origin finite"),
    ({"space": "scanner-xyz"}, "space must be one of"),
    ({"fields": {"a\nb": "1"}}, "no newlines"),
])
def test_bad_volumes_refused_and_nothing_written(tmp_path, kwargs, message):
    args = {"volume": np.zeros((2, 2, 2), np.float32), "origin_mm": (0, 0, 0), "directions_mm": np.eye(3), **kwargs}
    with pytest.raises(ValueError, match=message):
        write_nrrd(tmp_path / "v.nrrd", args.pop("volume"), **args)
    assert list(tmp_path.iterdir()) == []


def test_header_ends_in_one_blank_line():
    header = nrrd_header((1, 1, 1), np.float32, (0, 0, 0), np.eye(3))
    assert header.endswith(b"\n\n") and not header.endswith(b"\n\n\n")
