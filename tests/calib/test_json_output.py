import json

import numpy as np

from arreg.calib.json_output import to_jsonable, write_json


def test_nan_inf_and_numpy_become_strict_json(tmp_path):
    value = {"a": float("nan"), "b": [np.float32(1.5), np.inf], "c": np.arange(3), 4: (np.int64(7),)}
    assert to_jsonable(value) == {"a": None, "b": [1.5, None], "c": [0, 1, 2], "4": [7]}
    write_json(tmp_path / "x.json", value)
    assert json.loads((tmp_path / "x.json").read_text()) == {"a": None, "b": [1.5, None], "c": [0, 1, 2], "4": [7]}
