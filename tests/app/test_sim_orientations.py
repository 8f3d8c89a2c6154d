"""arreg sim collect --orientations hmd: a restricted collection, recorded in the CSV."""
import json

import numpy as np

from arreg.app.cli import main
from arreg.calib.readings_csv import read_readings
from arreg.tracking.sim.hmd_profile import HmdProfile


def test_sim_collect_hmd(tmp_path, capsys):
    hmd, human = tmp_path / "hmd.csv", tmp_path / "human.csv"
    assert main(["sim", "collect", "--samples", "40", "--seed", "3", "--orientations", "hmd", "-o", str(hmd),
                 "--quiet", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["orientations"] == "hmd"
    assert main(["sim", "collect", "--samples", "40", "--seed", "3", "-o", str(human), "--quiet"]) == 0
    assert "# orientations: hmd" in hmd.read_text() and "orientations" not in human.read_text()
    prof = HmdProfile.from_rig()
    r_hmd, r_human = read_readings(hmd), read_readings(human)
    truth = np.asarray(r_hmd.source) == "truth"
    assert prof.contains(r_hmd.quat_wxyz[truth]).mean() > 0.95
    assert prof.contains(r_human.quat_wxyz[np.asarray(r_human.source) == "truth"]).mean() < 0.5
