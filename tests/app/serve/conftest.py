"""Small correction models around the sim:// head trajectory, built as a lab would build them."""
import numpy as np
import pytest

from arreg.app.cli import main
from arreg.app.studies import orientation_dependence as st
from arreg.calib.readings_csv import write_readings
from arreg.tracking.resources import lab_path
from arreg.tracking.sim.lab import Lab

#: the box the ``head`` trajectory of ``sim://unc-lab`` moves in, with a margin (metres)
NEAR_HEAD = (np.array([0.25, -0.2, 0.3]), np.array([0.6, 0.2, 0.65]))


def _still_samples_near_head(path, lab, n: int, seed: int) -> None:
    rng = np.random.default_rng([seed, 0])
    lo, hi = NEAR_HEAD
    position = lo + rng.random((n, 3)) * (hi - lo)
    quat = st.human_orientations(rng.random((n, 3)), lab.config["operator"])
    write_readings(path, st.still_readings(lab, position, quat, seed),
                   [f"receiver_serial: {lab.receiver_serial}", "lab: unc-lab", f"seed: {seed}"])


@pytest.fixture(scope="session")
def models(tmp_path_factory):
    """``{"lut": path, "orientation-poly": path}``: built by ``arreg lut build`` for unc-lab's receiver."""
    d = tmp_path_factory.mktemp("serve_models")
    lab = Lab.from_toml(lab_path("unc-lab"))
    _still_samples_near_head(d / "train.csv", lab, 500, seed=7)
    out = {}
    for method in ("lut", "orientation-poly"):
        out[method] = d / f"{method}.npz"
        assert main(["lut", "build", str(d / "train.csv"), "-o", str(out[method]), "--method", method]) == 0
    return out
