"""The cart lab variants: a static steel cart (unc-lab-cart) and one wheeled in mid-run (unc-lab-cart-arrives)."""
import dataclasses

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from arreg.calib.errors import InputError
from arreg.tracking.fob.pose_sources import TrajectorySource
from arreg.tracking.fob.trajectory import head_motion
from arreg.tracking.resources import lab_path
from arreg.tracking.sim.distorters import InducedSphere
from arreg.tracking.sim.lab import Lab
from arreg.tracking.sim.operator import human_orientations
from arreg.tracking.sim.survey import survey_positions

CART_M = np.array([1.8, -0.1, 1.6])


@pytest.fixture(scope="module")
def cart_lab():
    return Lab.from_toml(lab_path("unc-lab-cart"))


@pytest.fixture(scope="module")
def arrives_lab():
    return Lab.from_toml(lab_path("unc-lab-cart-arrives"))


def _volume_poses(lab, n=4000, seed=0):
    rng = np.random.default_rng(seed)
    return survey_positions(lab, n, rng), human_orientations(rng.random((n, 3)), lab.config["operator"])


def test_cart_lab_is_unc_lab_plus_one_sphere(unc_lab, cart_lab):
    assert cart_lab.name == "unc-lab-cart"
    assert cart_lab.distorters[:-1] == unc_lab.distorters
    assert cart_lab.distorters[-1] == InducedSphere(tuple(CART_M), 2.7e-2)
    assert cart_lab.receiver_serial == unc_lab.receiver_serial
    assert_array_equal(cart_lab.config["volume"]["min_m"], unc_lab.config["volume"]["min_m"])
    assert cart_lab.config["operator"] == unc_lab.config["operator"]


def test_cart_changes_the_error_by_about_2_mm_in_the_volume_large_near_small_far(unc_lab, cart_lab):
    p, q = _volume_poses(unc_lab)
    moved_m = np.linalg.norm(cart_lab.measure_from_normals(p, q, None, False)[0]
                             - unc_lab.measure_from_normals(p, q, None, False)[0], axis=1)
    assert 1.8e-3 < moved_m.mean() < 2.2e-3  # the TOML and RESULTS.md say 1.98 mm
    distance = np.linalg.norm(p - CART_M, axis=1)
    assert moved_m[distance < 1.0].mean() > 10e-3 > 1e-3 > moved_m[distance > 1.6].mean()


def test_a_lab_without_moving_objects_ignores_time_bit_for_bit(cart_lab):
    p, q = _volume_poses(cart_lab, n=50, seed=3)
    normals = np.random.default_rng(4).standard_normal((50, 3, 3))
    static = cart_lab.measure_from_normals(p, q, normals)
    for t_s in (0.0, 1e5, np.linspace(0, 100, 50)):
        timed = cart_lab.measure_from_normals(p, q, normals, t_s=t_s)
        assert_array_equal(timed[0], static[0])
        assert_array_equal(timed[1], static[1])


def test_arriving_cart_leaves_readings_before_it_enters_identical_to_unc_lab(unc_lab, arrives_lab):
    obj = arrives_lab.moving[0]
    p, q = _volume_poses(unc_lab, n=60, seed=5)
    normals = np.random.default_rng(6).standard_normal((60, 3, 3))
    base = unc_lab.measure_from_normals(p, q, normals)
    t = np.linspace(0.0, obj.enters_at_s, 60, endpoint=False)
    for t_s in (None, 0.0, t):
        got = arrives_lab.measure_from_normals(p, q, normals, t_s=t_s)
        assert_array_equal(got[0], base[0])
        assert_array_equal(got[1], base[1])
    # A mixed batch: only the readings after it entered change. Equal to 1e-15 m, not bit for
    # bit: the solver stops when EVERY reading of a batch has converged (calib/physics/ideal_solver.py),
    # so a batch's other readings decide whether a reading gets one more (sub-femtometre) step.
    t_mixed = np.where(np.arange(60) % 2 == 0, 1.0, obj.enters_at_s + obj.duration_s)
    got = arrives_lab.measure_from_normals(p, q, normals, t_s=t_mixed, quantize=False)
    base = unc_lab.measure_from_normals(p, q, normals, quantize=False)
    assert_allclose(got[0][::2], base[0][::2], rtol=0, atol=1e-14)
    assert_allclose(got[1][::2], base[1][::2], rtol=0, atol=1e-14)
    assert np.all(np.any(got[0][1::2] != base[0][1::2], axis=1))


def test_arriving_cart_is_the_static_carts_steel_and_moves_from_door_to_beside_the_head(unc_lab, cart_lab,
                                                                                        arrives_lab):
    (obj,) = arrives_lab.moving
    assert obj.polarizability_m3 == cart_lab.distorters[-1].polarizability_m3  # one cart, two variants
    start, end = obj.enters_at_s, obj.enters_at_s + obj.duration_s
    assert_array_equal(obj.position_at(np.array([start, end, end + 100])),
                       [obj.from_m, obj.to_m, obj.to_m])
    parked = dataclasses.replace(unc_lab, distorters=unc_lab.distorters + (InducedSphere(obj.to_m, obj.polarizability_m3),))
    p, q = _volume_poses(unc_lab, n=40, seed=7)
    # The same physics as a parked sphere (summed in another order: equal to rounding).
    assert_allclose(arrives_lab.measure_from_normals(p, q, None, False, t_s=end + 1.0)[0],
                    parked.measure_from_normals(p, q, None, False)[0], rtol=0, atol=1e-12)
    # At the head of `arreg run --sim`: nothing before it enters, > 5 mm once parked.
    head = head_motion()
    times = np.linspace(0.0, 30.0, 301)
    hp, hq = head.at(times)
    added = arrives_lab.added_position_error_m(hp, hq, times)
    assert np.all(added[times < start] < 1e-14)  # zero but for the solver's batch-wide stop
    assert np.all(added[times >= end] > 5e-3)
    assert np.all(added[times < end - 1.0] < 1e-3)
    assert np.all(np.diff(added[(times >= start) & (times <= end)]) >= -1e-6)  # grows as it comes
    # Before the cart comes the TRUE error is the static room's.
    early = times < start
    assert_allclose(arrives_lab.position_error_m(hp, hq, times)[early],
                    unc_lab.position_error_m(hp[early], hq[early]), rtol=0, atol=1e-14)


def test_the_sim_source_passes_its_clock_to_the_lab(unc_lab, arrives_lab):
    """A trajectory source asks the lab at the trajectory's time: the FOB emulator's readings see the cart arrive."""
    head = head_motion()
    rng_a, rng_b = np.random.default_rng(0), np.random.default_rng(0)
    before, after = [0.5, 1.0, 5.9], [12.5, 20.0]
    timed = TrajectorySource(head, arrives_lab, rng_a).poses_at_times(before + after, [1])
    plain = TrajectorySource(head, unc_lab, rng_b).poses_at_times(before + after, [1])
    for (pa, _), (pb, _) in zip([r[0] for r in timed[:3]], [r[0] for r in plain[:3]]):
        assert_allclose(pa, pb, rtol=0, atol=1e-14)  # one batch: see the mixed-batch test above
    for (pa, _), (pb, _) in zip([r[0] for r in timed[3:]], [r[0] for r in plain[3:]]):
        assert np.linalg.norm(pa - pb) > 4e-3


def _variant(tmp_path, text, name="variant.toml"):
    (tmp_path / "base.toml").write_text(lab_path("unc-lab").read_text())
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize("text, key, reason", [
    ('extends = "base.toml"\n', "key name", "a variant must name itself"),
    ('extends = 3\nname = "v"\n', "key extends", "must be a string"),
    ('extends = "nope.toml"\nname = "v"\n', "key extends", "no such lab file"),
    ('extends = "variant.toml"\nname = "v"\n', "key extends", "extends itself"),
    ('extends = "base.toml"\nname = "v"\n[[metal_object]]\nposition_m = [1, 2]\npolarizability_m3 = 0.01\n',
     "key metal_object[0].position_m", "shape"),
    ('extends = "base.toml"\nname = "v"\n[[moving_object]]\nfrom_m = [4, 0, 1]\nto_m = [1, 0, 1]\n'
     'polarizability_m3 = 0.01\nenters_at_s = -1.0\nduration_s = 2.0\n', "key moving_object[0].enters_at_s", "out of range"),
    ('extends = "base.toml"\nname = "v"\n[[moving_object]]\nfrom_m = [4, 0, 1]\nto_m = [1, 0, 1]\n'
     'polarizability_m3 = 0.01\nenters_at_s = 1.0\n', "key moving_object[0].duration_s", "missing"),
])
def test_bad_variants_name_the_file_and_key(tmp_path, text, key, reason):
    path = _variant(tmp_path, text)
    with pytest.raises(InputError) as info:
        Lab.from_toml(path)
    message = str(info.value)
    assert str(path) in message and key in message and reason in message and "\n" not in message


def test_a_variant_overrides_values_and_appends_objects(tmp_path, unc_lab):
    path = _variant(tmp_path, 'extends = "base.toml"\nname = "v"\n[floor]\ncoefficient = 0.3\n'
                              '[[crt]]\nposition_m = [0.0, 3.0, 1.0]\npolarizability_m3 = 0.008\n')
    lab = Lab.from_toml(path)
    assert lab.config["floor"] == {"depth_m": 2.25, "coefficient": 0.3}
    assert len(lab.config["crt"]) == len(unc_lab.config["crt"]) + 1
    assert len(lab.config["conduit"]) == len(unc_lab.config["conduit"])  # not named: kept as they were
