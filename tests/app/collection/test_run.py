"""The collection workflow called from Python: no argparse, progress optional, a summary back."""
import numpy as np
import pytest

from arreg.app.collection.export import export_journal
from arreg.app.collection.journal import Journal
from arreg.app.collection.replay_plan import write_plan
from arreg.app.collection.run import CollectionSummary, run_collection
from arreg.calib.errors import InputError


def test_run_collection_returns_the_summary_and_calls_back_per_sample(tmp_path):
    started, committed = [], []
    summary = run_collection(tmp_path / "j.sqlite", 6, lab="unc-lab", seed=11, on_start=started.append,
                             on_sample=lambda st: committed.append(st.last.k))
    assert isinstance(summary, CollectionSummary)
    assert summary.samples_planned == 6 and summary.committed + summary.unplaceable == 6
    assert summary.taken_this_run == summary.committed
    assert summary.kept + summary.rejected == summary.committed and summary.lab == "unc-lab" and summary.seed == 11
    assert started == committed and len(committed) == summary.committed
    assert summary.to_json() == {"journal": str(tmp_path / "j.sqlite"), "samples_planned": 6,
                                 "committed": summary.committed, "kept": summary.kept, "rejected": summary.rejected,
                                 "taken_this_run": summary.taken_this_run, "unplaceable": summary.unplaceable,
                                 "rate_samples_per_s": summary.rate_samples_per_s, "seed": 11, "lab": "unc-lab"}
    with Journal.open(tmp_path / "j.sqlite", writable=False) as j:
        assert j.committed().tolist() == committed


def test_a_resumed_session_takes_only_what_is_missing_with_its_own_settings(tmp_path):
    run_collection(tmp_path / "part.sqlite", 3, lab="unc-lab", seed=5, tracker_readings=4)
    resumed = run_collection(tmp_path / "part.sqlite", 5, resume=True)  # lab, seed, readings: the journal's
    full = run_collection(tmp_path / "full.sqlite", 5, lab="unc-lab", seed=5, tracker_readings=4)
    assert resumed.committed == full.committed and resumed.taken_this_run == full.committed - 3
    for name in ("part", "full"):
        assert export_journal(tmp_path / f"{name}.sqlite", tmp_path / f"{name}.csv").samples == full.committed
    assert (tmp_path / "part.csv").read_bytes() == (tmp_path / "full.csv").read_bytes()
    with pytest.raises(InputError, match="--resume with seed=6 but the session has 5"):
        run_collection(tmp_path / "part.sqlite", 5, resume=True, seed=6)


def test_bad_requests_are_refused_before_any_device_is_opened(tmp_path):
    with pytest.raises(InputError, match="--samples: required"):
        run_collection(tmp_path / "j.sqlite", lab="unc-lab")
    with pytest.raises(InputError, match="no such journal"):
        run_collection(tmp_path / "none.sqlite", 3, resume=True)
    assert not any(tmp_path.iterdir())


def test_export_and_plan_summaries_are_their_commands_json(tmp_path):
    run_collection(tmp_path / "j.sqlite", 2, lab="unc-lab")
    exported = export_journal(tmp_path / "j.sqlite", tmp_path / "j.csv", kept_only=True)
    assert exported.to_json() == {"journal": str(tmp_path / "j.sqlite"), "output": str(tmp_path / "j.csv"),
                                  "samples": exported.samples}
    written = write_plan("unc-lab", 4, 0, tmp_path / "plan")
    assert written.to_json() == {"plan": str(tmp_path / "plan" / "plan.json"),
                                 "trajectory": str(tmp_path / "plan" / "trajectory.csv"),
                                 "truth": str(tmp_path / "plan" / "truth.csv"), "samples": 4,
                                 "cycle_s": pytest.approx(4 * 0.3)}
    assert written.plan.samples == 4 and np.isclose(written.plan.dwell_s, 0.3)
