"""``arreg lut volume``: the safe working volume as an NRRD file, its regions, its bad input."""
import json

import numpy as np
import pytest

from arreg.app.cli import main
from arreg.calib.correction import build_model, load_model, save_model
from arreg.calib.correction.synthetic import make_samples
from tests.app.correction.conftest import write_samples_csv
from tests.calib.test_nrrd import parse_nrrd, vectors


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("lut_volume")
    save_model(build_model("lut", make_samples(1500, seed=1, radius_m=0.5)), d / "m.npz")
    save_model(build_model("lut", make_samples(300, seed=3, radius_m=0.4), bound=False), d / "nobound.npz")
    return d


def test_volume_json_and_nrrd_agree(files, tmp_path, capsys):
    capsys.readouterr()
    out, labels = tmp_path / "v.nrrd", tmp_path / "l.nrrd"
    assert main(["lut", "volume", str(files / "m.npz"), "-o", str(out), "--spacing-mm", "40", "--labels", str(labels),
                 "--json", "--quiet"]) == 0
    j = json.loads(capsys.readouterr().out)
    fields, keys, _, raw = parse_nrrd(out)
    assert fields["space"] == "right-anterior-superior" and keys["arreg_method"] == "lut"
    assert fields["sizes"] == " ".join(map(str, j["shape"])) and j["spacing_m"] == pytest.approx(0.04)
    np.testing.assert_allclose(vectors(fields["space origin"])[0], 1000 * np.array(j["origin_m"]))
    np.testing.assert_allclose(vectors(fields["space directions"]), 40.0 * np.eye(3))
    data = np.frombuffer(raw, "<f4").reshape(j["shape"], order="F")
    inside = data < j["outside_value_mm"]
    assert j["calibrated_voxels"] == int(inside.sum()) > 0
    for r in j["regions"]:
        region = data < 1000 * r["threshold_m"]
        assert r["voxels"] == int(region.sum())
        assert r["fraction_of_calibrated"] == pytest.approx(region.sum() / inside.sum())
        if r["voxels"]:
            ijk = np.argwhere(region)
            np.testing.assert_allclose(r["bbox_min_m"], np.array(j["origin_m"]) + 0.04 * ijk.min(axis=0), atol=1e-9)
    _, _, _, raw_labels = parse_nrrd(labels)
    lab = np.frombuffer(raw_labels, np.uint8).reshape(j["shape"], order="F")
    np.testing.assert_array_equal(lab == 0, ~inside)
    assert j["orientation"] == "p95" and j["frame"] == "transmitter"


def test_volume_human_output_names_each_region(files, tmp_path, capsys):
    capsys.readouterr()
    assert main(["lut", "volume", str(files / "m.npz"), "-o", str(tmp_path / "v.nrrd"), "--spacing-mm", "50",
                 "--orientation", "identity", "--quiet"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert "identity orientation" in out[0] and "transmitter frame" in out[0]
    assert [line.split(":")[0].strip() for line in out[1:4]] == ["bound < 1 mm", "bound < 2 mm", "bound < 5 mm"]
    assert all("% of the calibrated volume" in line for line in out[1:4])


@pytest.mark.parametrize("extra, message", [
    (["--orientation", "upside-down"], "--orientation: 'upside-down'"),
    (["--spacing-mm", "1"], "use a larger spacing"),
])
def test_bad_options_one_line_exit_2_nothing_written(files, tmp_path, capsys, extra, message):
    capsys.readouterr()
    out = tmp_path / "v.nrrd"
    assert main(["lut", "volume", str(files / "m.npz"), "-o", str(out), "--quiet", *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err and err.startswith("arreg: error: ")
    assert not out.exists()


def test_model_without_bound_names_lut_build(files, tmp_path, capsys):
    capsys.readouterr()
    out = tmp_path / "v.nrrd"
    assert main(["lut", "volume", str(files / "nobound.npz"), "-o", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "nobound.npz" in err and "'arreg lut build'" in err
    assert list(tmp_path.iterdir()) == []


def test_output_path_problems_one_line_exit_2(files, tmp_path, capsys):
    (tmp_path / "a_file").write_text("x")
    (tmp_path / "a_dir").mkdir()
    for out in (tmp_path / "a_file" / "v.nrrd", tmp_path / "a_dir"):
        capsys.readouterr()
        assert main(["lut", "volume", str(files / "m.npz"), "-o", str(out), "--spacing-mm", "50", "--quiet"]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and err.startswith(f"arreg: error: {out}: ")
        assert "is a file, not a folder" in err or "is a folder" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_dir", "a_file"] and not any((tmp_path / "a_dir").iterdir())


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_held_out_readings_in_the_2mm_region_are_within_2mm(tmp_path, capsys):
    """The issue's check on the simulated unc-lab (figures at 12801 samples: benchmarks/RESULTS.md,
    "Safe working volume"): train and test sessions from different seeds; of the held-out
    readings whose measured position lies in the map's 2 mm region, >= 95 % are corrected to
    within 2 mm (over the readings whose truth passes the noise cut-offs)."""
    from arreg.app.correction.volume_file import check_region, safe_volume
    from arreg.calib.readings_csv import read_readings
    from arreg.calib.samples import summarize_samples

    for name, n, seed in (("train", 3000, 1), ("test", 3000, 2)):
        assert main(["sim", "collect", "--lab", "unc-lab", "--samples", str(n), "--seed", str(seed),
                     "-o", str(tmp_path / f"{name}.csv"), "--quiet"]) == 0
    assert main(["lut", "build", str(tmp_path / "train.csv"), "--method", "orientation-poly",
                 "-o", str(tmp_path / "m.npz")]) == 0
    capsys.readouterr()
    assert main(["lut", "volume", str(tmp_path / "m.npz"), "-o", str(tmp_path / "v.nrrd"), "--json", "--quiet"]) == 0
    two_mm = [r for r in json.loads(capsys.readouterr().out)["regions"] if r["threshold_m"] == 0.002][0]
    assert two_mm["fraction_of_calibrated"] > 0.02
    model = load_model(tmp_path / "m.npz")
    test = summarize_samples(read_readings(tmp_path / "test.csv"))
    check = check_region(safe_volume(model, 0.02), model, test, 0.002)
    assert check.quiet_in_region >= 100  # not an empty or trivially small region
    assert check.quiet_fraction >= 0.95
    assert check.fraction >= 0.90  # noisy readings too, whose truth moved during the sample
