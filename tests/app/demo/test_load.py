"""The machine's load around the throughput measurement: when it counts as busy, what is recorded."""
from arreg.app.demo import load


def test_busy_when_other_jobs_want_more_cores_than_the_measurement_leaves():
    # 2 cores, the measurement alone: a second runnable process still has a core, a third does not
    assert not load.busy(2.0, n_cores=2, own_processes=1)
    assert load.busy(2.6, n_cores=2, own_processes=1)
    # the demo's side process counts as its own, not as another job's
    assert not load.busy(1.9, n_cores=2, own_processes=2)
    assert load.busy(3.5, n_cores=4, own_processes=1) is False and load.busy(4.2, n_cores=4, own_processes=1)


def test_record_judges_the_larger_one_minute_load(monkeypatch):
    monkeypatch.setattr(load, "cores", lambda: 2)
    r = load.load_record([1.0, 0.5, 0.2], [3.4, 1.0, 0.3], own_processes=1)
    assert r == {"cores": 2, "own_processes": 1, "load_before": [1.0, 0.5, 0.2], "load_after": [3.4, 1.0, 0.3],
                 "load_1min": 3.4, "busy": True}
    assert load.load_record([], [], 1)["busy"] is False  # no load average on this OS: never called busy
