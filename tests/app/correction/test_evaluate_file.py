from arreg.app.correction.build_file import build_model_file
from arreg.app.correction.evaluate_file import evaluate_csv
from arreg.calib.correction.table_options import TableOptions


def test_evaluation_table_and_json_agree(csvs, tmp_path):
    build_model_file(csvs / "train.csv", tmp_path / "m.npz", table=TableOptions(resolution=0.1))
    evaluation = evaluate_csv(tmp_path / "m.npz", csvs / "test.csv")
    r = evaluation.to_json()
    assert evaluation.warnings == () and r["evaluated"] == r["inside"] <= 200
    lines = evaluation.lines()
    assert lines[0] == (f"lut (world error frame) on {csvs / 'test.csv'}: {r['evaluated']} samples evaluated "
                        f"({r['inside']} inside, {r['outside']} outside)")
    assert lines[1].split() == ["mean", "median", "p95", "max"]
    assert lines[3].split()[-4:] == [f"{r['position_mm']['after'][k]:.2f}" for k in ("mean", "median", "p95", "max")]
    assert len(lines) == 8 and lines[-2].startswith("made worse: position ") and lines[-1].startswith("95 % bound")
    everything = evaluate_csv(tmp_path / "m.npz", csvs / "other.csv", include_outside=True)
    assert everything.to_json()["evaluated"] == 50 and "RX-2" in everything.warnings[0]
