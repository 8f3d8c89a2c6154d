"""The experiments on a small simulated collection (the full 12801-sample run is `arreg experiment all`)."""
import numpy as np
import pytest

from arreg.app.studies.paper_experiments import EXPERIMENTS, Context, run_experiments


@pytest.fixture(scope="module")
def results():
    ctx = Context(samples=1500, test_samples=60, seed=3)
    return {name: run(ctx) for name, run in EXPERIMENTS.items()}


def test_dependent_and_independent_reduce_error(results):
    dep, ind = results["dependent"]["ours"], results["independent"]["ours"]
    assert dep["evaluated"] > 500 and ind["evaluated"] > 50
    for r in (dep, ind):
        assert r["position_mm"]["after"]["mean"] < r["position_mm"]["before"]["mean"]
        assert r["orientation_deg"]["after"]["mean"] < r["orientation_deg"]["before"]["mean"]
    assert results["dependent"]["paper"]["position_mm"]["after"]["mean"] == 5.0
    assert set(results["independent"]["methods"]) == {"lut", "polynomial", "rbf-thin-plate", "rbf-multiquadric"}
    assert results["independent"]["better_error_frame"] in ("local", "world")


def test_outdoor_orientation_resolution_have_numbers(results):
    out = results["outdoor"]["ours"]
    assert 0 < out["samples"] <= 87 and np.isfinite(out["position_mm"]["mean"])
    trials = results["orientation"]["ours"]
    assert len(trials) == 2
    for t in trials:
        # orientation error varies with orientation at a fixed position (the paper's finding)
        assert t["before_deg"]["max"] - t["before_deg"]["min"] > 0.5
        assert np.array(t["grid_deg"]["before"]).shape == (18, 9)
    res = results["resolution"]["ours"]
    assert res["points"] > 0 and res["position_mm_mean"] > 0


def test_run_experiments_runs_the_named_ones_in_order():
    started, done = [], []
    ctx = Context(samples=800, test_samples=30, seed=3)
    result = run_experiments(ctx, ["resolution", "dependent"], on_start=started.append,
                             on_done=lambda name, r: done.append((name, r)))
    assert started == ["resolution", "dependent"] and [n for n, _ in done] == started
    doc = result.to_json()
    assert list(doc) == started and doc["resolution"] is done[0][1]
    assert doc["resolution"]["paper"]["position_mm_mean"] == 4.7
