import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.calib import rotations as rot
from arreg.calib.auxiliary import AuxiliaryTransforms
from arreg.calib.errors import InputError
from arreg.calib.importers.auxiliary_json import load_auxiliary, save_auxiliary
from arreg.calib.transforms import Pose


def test_roundtrip_and_transmitter2base_alternative(tmp_path, rng):
    aux = AuxiliaryTransforms(Pose(rng.normal(size=3), rot.normalize(rng.normal(size=4)), "receiver", "tip"),
                              Pose(rng.normal(size=3), rot.normalize(rng.normal(size=4)), "base", "transmitter"))
    save_auxiliary(tmp_path / "aux.json", aux, {"residuals": {"rms_m": 0.001}})
    back = load_auxiliary(tmp_path / "aux.json")
    assert_allclose(back.receiver2tip.as_matrix(), aux.receiver2tip.as_matrix(), atol=1e-12)
    doc = json.loads((tmp_path / "aux.json").read_text())
    inv = aux.base2transmitter.inverse()
    doc["transmitter2base"] = {"position_m": inv.position_m.tolist(), "quat_wxyz": inv.quat_wxyz.tolist()}
    del doc["base2transmitter"]
    (tmp_path / "aux2.json").write_text(json.dumps(doc))
    assert_allclose(load_auxiliary(tmp_path / "aux2.json").base2transmitter.as_matrix(),
                    aux.base2transmitter.as_matrix(), atol=1e-12)


@pytest.mark.parametrize("text, match", [
    ("{", "line 1, column 2: not valid JSON"),
    ("[]", "must be a JSON object"),
    ('{"base2transmitter": {}}', "field receiver2tip: missing"),
    ('{"receiver2tip": {"position_m": [0, 0], "quat_wxyz": [1, 0, 0, 0]}}', r"receiver2tip.position_m: must be a list of 3"),
    ('{"receiver2tip": {"position_m": [0, 0, NaN], "quat_wxyz": [1, 0, 0, 0]}}', "contains NaN"),
    ('{"receiver2tip": {"position_m": [0, 0, 0], "quat_wxyz": [2, 0, 0, 0]}}', "quaternion norm 2.000000"),
    ('{"receiver2tip": {"position_m": [0, 0, 0], "quat_wxyz": [1, 0, 0, 0]}}', "field base2transmitter: missing"),
])
def test_bad_files_name_the_field(tmp_path, text, match):
    (tmp_path / "a.json").write_text(text)
    with pytest.raises(InputError, match=match):
        load_auxiliary(tmp_path / "a.json")


def test_identity_closes_nothing():
    m = np.eye(4)
    m[:3, 3] = [1, 2, 3]
    assert_allclose(AuxiliaryTransforms.identity().receiver2transmitter(m), m)
