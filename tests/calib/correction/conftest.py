import pytest

from arreg.calib.correction.synthetic import make_samples


@pytest.fixture(scope="module")
def train_world():
    return make_samples(3000, seed=1, frame="world", radius_m=0.6)


@pytest.fixture(scope="module")
def test_world():
    return make_samples(600, seed=2, frame="world", radius_m=0.55)
