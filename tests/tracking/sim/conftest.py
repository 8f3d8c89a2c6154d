import pytest

from arreg.tracking.resources import lab_path
from arreg.tracking.sim.lab import Lab


@pytest.fixture(scope="session")
def unc_lab():
    return Lab.from_toml(lab_path("unc-lab"))


@pytest.fixture(scope="session")
def outdoors_lab():
    return Lab.from_toml(lab_path("outdoors"))


@pytest.fixture(scope="session")
def ideal_lab():
    return Lab.from_toml(lab_path("undistorted"))
