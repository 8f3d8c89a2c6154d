import pytest

from arreg.app.correction.build_file import BuiltModel, build_model_file, method_params
from arreg.calib.correction import load_model, method_names
from arreg.calib.correction.table_options import TableOptions
from arreg.calib.errors import InputError
from arreg.calib.noise_cutoffs import NoiseCutoffs

TABLE = TableOptions(resolution=0.1)


def test_each_method_takes_its_own_parameters():
    assert method_params("lut", TABLE, degree=3) == {"resolution": 0.1, "sigma": 0.05, "cutoff": 0.15,
                                                     "min_samples": 2, "min_weight": 0.01, "corners": "slerp"}
    assert method_params("polynomial", TABLE, None) == {"degree": None}
    lut_prefixed = {f"lut_{k}": v for k, v in method_params("lut", TABLE, None).items()}
    assert method_params("orientation-lut", TABLE, 3) == lut_prefixed
    assert method_params("orientation-poly", TABLE, None) == lut_prefixed
    assert method_params("orientation-poly", TABLE, 2) == {**lut_prefixed, "degree": 2}
    assert method_params("rbf-thin-plate", TABLE, 3) == {}
    assert method_params("physics", TABLE, 3) == lut_prefixed
    assert set(method_names()) == {"lut", "polynomial", "rbf-thin-plate", "rbf-multiquadric", "orientation-lut",
                                   "orientation-poly", "physics"}  # a new method needs a line in method_params


def test_build_writes_the_model_and_says_what_it_used(csvs, tmp_path):
    built = build_model_file(csvs / "train.csv", tmp_path / "m.npz", "lut", table=TABLE,
                             cutoffs=NoiseCutoffs(max_noise_pos=0.03))
    model = load_model(tmp_path / "m.npz")
    assert built.metadata == model.metadata and built.to_json() == {**model.metadata, "bound": model.bound.metadata}
    assert model.metadata["noise_cutoffs"]["max_noise_pos"] == 0.03 and model.metadata["params"]["resolution"] == 0.1
    grid = model.metadata["grid"]
    assert built.line().startswith(f"{tmp_path / 'm.npz'}: lut from 1500 samples (0 rejected as noisy), grid "
                                   f"{grid['shape']} with {grid['valid_points']} of {grid['points']} points computed; "
                                   "95 % error bound from 5-fold blocked CV")


def test_parameters_the_method_refuses_name_the_csv(csvs, tmp_path):
    with pytest.raises(InputError, match=r"train\.csv: .*sigma and cutoff must be positive"):
        build_model_file(csvs / "train.csv", tmp_path / "m.npz", table=TableOptions(sigma=0.0))
    assert not (tmp_path / "m.npz").exists()


def test_a_physics_fallback_is_a_warning():
    meta = {"samples_used": 10, "samples_rejected": 0,
            "physics": {"accepted": False, "reason": "held-out position error not reduced", "method": "orientation-poly"}}
    built = BuiltModel("m.npz", "physics", meta)
    assert built.warnings == ["physics: measurement model not used (held-out position error not reduced); "
                              "the model is orientation-poly"]
    meta["physics"] = {"accepted": True, "method": "lut", "validation": {"explained": {
        "position_mm": {"raw": 30.0, "after_physics": 1.0, "after_residual": 0.5},
        "orientation_deg": {"raw": 3.0, "after_physics": 0.1, "after_residual": 0.05}}}}
    assert built.warnings == [] and "30.00 -> 1.00 -> 0.50 mm" in built.line()


def test_physics_prints_the_fitted_coil_matrices_with_their_uncertainty():
    params = {f"receiver_C{i}{j}": {"value": float(i == j) + 0.01 * (i - j), "std": 2e-5} for i in range(3) for j in range(3)}
    params |= {f"transmitter_G{i}{j}": {"value": 1.002 if i == j else 0.003, "std": 1e-5}
               for i in range(3) for j in range(3) if (i, j) != (2, 2)}
    params |= {"floor_depth_m": {"value": 2.25, "std": 0.003}, "floor_coefficient": {"value": 0.56, "std": 0.004}}
    meta = {"samples_used": 10, "samples_rejected": 0, "physics": {"accepted": True, "method": "lut", "fit": {"params": params}}}
    lines = BuiltModel("m.npz", "physics", meta).line().splitlines()
    assert lines[1].startswith("  receiver coil matrix C (± 1 std): [+1.00000 ± 0.00002, -0.01000 ± 0.00002")
    assert lines[2].endswith("+0.99600 (3 - G00 - G11)]")  # G's mean diagonal is 1
    assert lines[3] == "  floor image: depth 2.250 ± 0.003 m, coefficient 0.560 ± 0.004"
