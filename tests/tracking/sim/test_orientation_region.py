"""Orientation regions: parsing, membership, and the simulated operator restricted to one."""
import numpy as np
import pytest

from arreg.calib import rotations as rot
from arreg.tracking.resources import lab_path
from arreg.tracking.sim.lab import Lab
from arreg.tracking.sim.operator import generate_session
from arreg.tracking.sim.orientation_region import OrientationRegion


@pytest.fixture(scope="module")
def lab():
    return Lab.from_toml(lab_path("unc-lab"))


def test_parse_named_and_numeric_centres():
    r = OrientationRegion.parse("level:70")
    assert r.center_rpy_deg == (0.0, 0.0, 0.0) and r.radius_deg == 70.0 and not r.outside and str(r) == "level:70"
    c = OrientationRegion.parse("!10,-5,90:45")
    assert c.outside and c.center_rpy_deg == (10.0, -5.0, 90.0) and str(c) == "!10,-5,90:45"
    assert str(r.complement(40.0)) == "!level:110"


@pytest.mark.parametrize("text, message", [
    ("level", "expected"), (":30", "expected"), ("level:x", "not a number"), ("level:181", "0..180"),
    ("up:10", "neither"), ("1,2:10", "three finite"), ("1,2,nan:10", "three finite"),
])
def test_parse_refuses_bad_text(text, message):
    with pytest.raises(ValueError, match=message):
        OrientationRegion.parse(text)


def test_contains_is_the_geodesic_ball_roll_pitch_yaw():
    region = OrientationRegion.parse("0,0,90:30")  # yaw (azimuth) 90 deg
    az = np.radians([90.0, 115.0, 125.0, 62.0, 55.0])
    q = rot.quat_from_euler_zyx(az, np.zeros(5), np.zeros(5))
    assert region.contains(q).tolist() == [True, True, False, True, False]
    np.testing.assert_allclose(region.distance_deg(q), [0.0, 25.0, 35.0, 28.0, 35.0], atol=1e-9)
    # roll about the receiver's own x axis counts the same as azimuth
    rolled = rot.quat_from_euler_zyx(np.radians(90.0), 0.0, np.radians(20.0))
    assert region.contains(rolled) and not OrientationRegion.parse("!0,0,90:30").contains(rolled)


def test_restricted_session_stays_inside_and_samples_depend_only_on_seed_and_id(lab):
    region = OrientationRegion.parse("level:70")
    whole = generate_session(lab, 12, seed=5, region=region)
    part = generate_session(lab, 4, seed=5, first_sample=6, region=region)
    np.testing.assert_array_equal(part.truth_quat_wxyz, whole.truth_quat_wxyz[6:10])
    still = ~whole.moving
    assert region.distance_deg(whole.truth_quat_wxyz[still]).max() <= 70.0 + 0.05  # hand tremor, ~0.01 deg
    free = generate_session(lab, 12, seed=5)
    assert free.truth_quat_wxyz.shape == whole.truth_quat_wxyz.shape
    assert not np.allclose(free.truth_quat_wxyz, whole.truth_quat_wxyz)


def test_a_region_the_profile_hardly_reaches_is_refused(lab):
    with pytest.raises(ValueError, match="too few"):
        generate_session(lab, 20, seed=0, region=OrientationRegion.parse("0,90,0:2"))
