from arreg.calib.importers.auxiliary_json import save_auxiliary
from arreg.calib.importers.conversion import import_ndi, import_unc
from arreg.calib.importers.unc import write_unc
from arreg.calib.readings_csv import read_readings

from .conftest import ndi_tsv, unc_session


def test_unc_recording_to_csv_and_its_counts(tmp_path, rng):
    aux, _, _, data = unc_session(rng, n=5)
    write_unc(tmp_path / "s.dat", *data)
    save_auxiliary(tmp_path / "aux.json", aux)
    done = import_unc(tmp_path / "s.dat", tmp_path / "aux.json", tmp_path / "s.csv")
    assert (done.format, done.samples, done.tracker_rows, done.truth_rows) == ("unc-magtrack", 5, 55, 15)
    assert len(read_readings(tmp_path / "s.csv")) == 70
    assert done.to_json()["input"] == str(tmp_path / "s.dat")


def test_ndi_recording_without_aux_closes_truth_with_identity(tmp_path, rng):
    path, _, t = ndi_tsv(tmp_path, rng)
    done = import_ndi(path, tmp_path / "o.csv", tracker_port=1, truth_port=2, rows_per_sample=2)
    assert (done.format, done.samples, done.tracker_rows, done.truth_rows) == ("ndi-track-tsv", 3, 6, 6)
    assert done.line() == f"wrote 3 samples (6 tracker, 6 truth rows) to {tmp_path / 'o.csv'}"
    truth = read_readings(tmp_path / "o.csv").of_source("truth")
    assert abs(truth.position_m - t[:, 1] / 1000).max() < 1e-12
