import numpy as np
import pytest
from numpy.testing import assert_allclose

from arreg.calib import rotations as rot
from arreg.calib.frame_graph import FrameGraph
from arreg.calib.transforms import Pose, invert_transform, transform_from_pq


def _rand(rng, n=None):
    shape = () if n is None else (n,)
    return transform_from_pq(rng.uniform(-1, 1, shape + (3,)), rot.normalize(rng.normal(size=shape + (4,))))


def _faro_loop(rng, n=5):
    """The paper's loop with exact transforms: receiver→tip→base→transmitter and the FOB reading."""
    receiver2tip, base2transmitter, tip2base = _rand(rng), _rand(rng), _rand(rng, n)
    receiver2transmitter = base2transmitter @ tip2base @ receiver2tip
    g = (FrameGraph().add("receiver", "tip", receiver2tip).add("tip", "base", tip2base)
         .add("base", "transmitter", base2transmitter))
    return g, receiver2transmitter


def test_resolves_chains_both_ways(rng):
    a2b, b2c, c2d = _rand(rng), _rand(rng), _rand(rng)
    g = FrameGraph().add("a", "b", a2b).add("b", "c", b2c).add("c", "d", c2d)
    assert g.path("a", "d") == ["a", "b", "c", "d"]
    assert_allclose(g.get("a", "d"), c2d @ b2c @ a2b, atol=1e-12)
    assert_allclose(g.get("d", "a"), invert_transform(c2d @ b2c @ a2b), atol=1e-12)
    assert_allclose(g.get("b", "b"), np.eye(4))
    pose = g.get_pose("a", "c")
    assert (pose.src, pose.dst) == ("a", "c")
    assert_allclose(pose.as_matrix(), b2c @ a2b, atol=1e-12)


def test_exact_loop_closes_and_perturbed_one_does_not(rng):
    g, receiver2transmitter = _faro_loop(rng)
    g.add("receiver", "transmitter", receiver2transmitter)
    loop = ["receiver", "tip", "base", "transmitter"]
    check = g.check_loop(loop, tolerance_m=1e-9, tolerance_deg=1e-6)
    assert check.position_m.shape == (5,)
    assert check.closed
    bumped = receiver2transmitter.copy()
    bumped[2, 0, 3] += 0.01
    g.add("receiver", "transmitter", bumped)
    check = g.check_loop(loop, tolerance_m=1e-3, tolerance_deg=1.0)
    assert not check.closed
    assert_allclose(check.position_m[2], 0.01, rtol=1e-9)
    assert_allclose(np.delete(check.position_m, 2), 0, atol=1e-9)


def test_batched_chain_resolves_per_sample(rng):
    g, receiver2transmitter = _faro_loop(rng)
    assert_allclose(g.get("receiver", "transmitter"), receiver2transmitter, atol=1e-12)


def test_pose_edges_must_name_their_frames(rng):
    p = Pose(np.zeros(3), rot.IDENTITY_WXYZ, "rod", "tip")
    FrameGraph().add("rod", "tip", p)
    with pytest.raises(ValueError, match="added as"):
        FrameGraph().add("tip", "rod", p)


def test_errors_name_the_problem(rng):
    g = FrameGraph().add("a", "b", _rand(rng)).add("c", "d", _rand(rng))
    with pytest.raises(KeyError, match="no chain"):
        g.get("a", "d")
    with pytest.raises(KeyError, match="unknown frame"):
        g.get("a", "z")
    with pytest.raises(KeyError, match="no transform between"):
        g.compose(["a", "c"])
    with pytest.raises(ValueError, match=r"\(4, 4\)"):
        g.add("a", "e", np.eye(3))
