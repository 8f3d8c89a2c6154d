import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.calib import rotations as rot
from arreg.calib.auxiliary import AuxiliaryTransforms
from arreg.calib.errors import InputError
from arreg.calib.importers.unc import read_unc, record_bytes, write_unc
from arreg.calib.readings_csv import read_readings, write_readings

from .conftest import unc_session


def test_roundtrip_closes_loop_and_reorders_quaternions(tmp_path, rng):
    aux, true_pos, true_q, data = unc_session(rng)
    path = tmp_path / "s.dat"
    write_unc(path, *data)
    assert path.stat().st_size == 4 * record_bytes()
    readings, elapsed = read_unc(path, aux)
    assert_allclose(elapsed, [0, 0.5, 1.0, 1.5])
    tracker, truth = readings.of_source("tracker"), readings.of_source("truth")
    assert len(tracker) == 44 and len(truth) == 12
    assert_allclose(tracker.position_m, data[0].reshape(-1, 3))
    assert_allclose(tracker.quat_wxyz, data[1].reshape(-1, 4))
    assert_allclose(truth.position_m, np.repeat(true_pos, 3, axis=0), atol=1e-12)
    assert_allclose(rot.angle_between_deg(truth.quat_wxyz, np.repeat(true_q, 3, axis=0)), 0, atol=1e-6)
    # Sample ids group each sample's 14 rows; the result round-trips through the interchange CSV.
    assert (np.bincount(readings.sample) == 14).all()
    write_readings(tmp_path / "s.csv", readings)
    assert_allclose(read_readings(tmp_path / "s.csv").position_m, readings.position_m)


def test_big_endian_layout_is_x_y_z_qx_qy_qz_qw(tmp_path):
    q = rot.normalize(np.array([0.5, 0.1, 0.2, 0.3]))
    record = np.concatenate([np.tile([1.0, 2.0, 3.0, q[1], q[2], q[3], q[0]], 14), [7.0]])
    path = tmp_path / "one.dat"
    path.write_bytes(record.astype(">f8").tobytes())
    readings, elapsed = read_unc(path, AuxiliaryTransforms.identity())
    assert_allclose(readings.position_m[0], [1, 2, 3])
    assert_allclose(readings.quat_wxyz[0], q)
    assert elapsed.tolist() == [7.0]


def _bytes(tmp_path, rng):
    aux, _, _, data = unc_session(rng, n=3)
    path = tmp_path / "s.dat"
    write_unc(path, *data)
    return aux, path, bytearray(path.read_bytes())


def test_truncated_record_names_its_byte_offset(tmp_path, rng):
    aux, path, raw = _bytes(tmp_path, rng)
    path.write_bytes(raw[:-100])
    with pytest.raises(InputError, match=rf"byte {2 * record_bytes()}: truncated record: {record_bytes() - 100} of"):
        read_unc(path, aux)


def test_nan_names_byte_and_field(tmp_path, rng):
    aux, path, raw = _bytes(tmp_path, rng)
    offset = record_bytes() + (12 * 7 + 1) * 8  # sample 1, Faro reading 1, y
    raw[offset:offset + 8] = np.array([np.nan], ">f8").tobytes()
    path.write_bytes(raw)
    with pytest.raises(InputError, match=rf"byte {offset}, Faro reading 1 field y: not finite"):
        read_unc(path, aux)


def test_non_unit_quaternion_and_elapsed_inf_and_empty(tmp_path, rng):
    aux, path, raw = _bytes(tmp_path, rng)
    bad = raw.copy()
    bad[3 * 8:4 * 8] = np.array([5.0], ">f8").tobytes()
    path.write_bytes(bad)
    with pytest.raises(InputError, match=r"byte 24, FOB reading 0 field qx: quaternion norm"):
        read_unc(path, aux)
    bad = raw.copy()
    bad[record_bytes() - 8:record_bytes()] = np.array([np.inf], ">f8").tobytes()
    path.write_bytes(bad)
    with pytest.raises(InputError, match=rf"byte {record_bytes() - 8}, field elapsed seconds"):
        read_unc(path, aux)
    bad = raw.copy()
    bad[(11 * 7 + 2) * 8:(11 * 7 + 3) * 8] = np.array([812.5], ">f8").tobytes()
    path.write_bytes(bad)
    with pytest.raises(InputError, match=r"byte 632, Faro reading 0 field z: 812.5 is not a plausible position"):
        read_unc(path, aux)
    path.write_bytes(b"")
    with pytest.raises(InputError, match="empty file"):
        read_unc(path, aux)
