"""The machine's load around the throughput measurement: when it counts as busy, what is recorded."""
from arreg.app.demo import load


def test_busy_when_other_jobs_want_more_cores_than_the_measurement_leaves():
    # 2 cores, the measurement alone: a second runnable process still has a core, a third does not
    assert not load.busy(2.0, n_cores=2)
    assert load.busy(2.6, n_cores=2)
    # the demo's side process running beside it (two of ours): still fair while every process has a core
    assert not load.busy(1.9, n_cores=2)
    assert load.busy(3.5, n_cores=4) is False and load.busy(4.2, n_cores=4)


def test_record_judges_the_larger_one_minute_load(monkeypatch):
    monkeypatch.setattr(load, "cores", lambda: 2)
    r = load.load_record([1.0, 0.5, 0.2], [3.4, 1.0, 0.3], own_processes=1)
    assert r == {"cores": 2, "own_processes": 1, "load_before": [1.0, 0.5, 0.2], "load_after": [3.4, 1.0, 0.3],
                 "load_1min": 3.4, "busy": True}
    assert load.load_record([], [], 1)["busy"] is False  # no load average on this OS: never called busy


def _throughput(monkeypatch, tmp_path, loads, ratios):
    """The throughput step with a fake pipeline (``ratios`` x real time, one per attempt) and
    1-minute loads ``loads`` (read before and after each attempt)."""
    import json

    from arreg.app.demo import steps
    from arreg.app.demo.config import DemoConfig
    from arreg.app.pipeline import run
    from arreg.app.report.layout import RunLayout

    readings, results = iter(loads), iter(ratios)
    monkeypatch.setattr(load, "cores", lambda: 2)
    monkeypatch.setattr(load, "load_average", lambda: [next(readings), 1.0, 1.0])
    monkeypatch.setattr(steps, "_pipeline_config", lambda *a, **k: None)
    monkeypatch.setattr(run, "run_pipeline", lambda *a, **k: (lambda r: {"fps": 30 * r, "realtime_ratio": r})(
        next(results)))
    layout = RunLayout.at(tmp_path)
    layout.throughput.mkdir(exist_ok=True)
    result = steps.step_throughput(DemoConfig.quick_config(out=str(tmp_path)), layout)
    return result, json.loads(layout.throughput_load_json.read_text())


def test_throughput_is_measured_once_more_when_busy_and_short(monkeypatch, tmp_path):
    result, record = _throughput(monkeypatch, tmp_path, [3.5, 3.7, 1.2, 1.1], [0.8, 2.4])
    assert result["realtime_ratio"] == 2.4 and len(record["attempts"]) == 2
    assert record["attempts"][0]["busy"] and not record["busy"] and record["load_1min"] == 1.2


def test_throughput_is_not_repeated_when_quiet_or_already_fast(monkeypatch, tmp_path):
    _, quiet = _throughput(monkeypatch, tmp_path, [0.9, 1.1], [0.8])
    assert len(quiet["attempts"]) == 1 and quiet["busy"] is False
    _, fast = _throughput(monkeypatch, tmp_path, [3.5, 3.7], [2.6])
    assert len(fast["attempts"]) == 1 and fast["busy"] is True and fast["realtime_ratio"] == 2.6
