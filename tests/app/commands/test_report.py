"""``arreg report RUN_DIR`` through the command line."""
import json

from arreg.app.cli import main


def test_cli_json_and_exit_code(tmp_path, capsys):
    assert main(["report", str(tmp_path), "--json", "--no-progress"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["report"].endswith("report.html") and "loop" in out["missing"]
    assert main(["report", str(tmp_path / "missing"), "--no-progress"]) == 2
    assert "arreg: error:" in capsys.readouterr().err


def test_cli_prints_the_summary_and_where_the_files_are(tmp_path, capsys):
    assert main(["report", str(tmp_path), "--no-progress"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert "missing loop: no loop/loop.json" in lines
    assert lines[-2:] == [f"report: {tmp_path / 'report.html'}", f"metrics: {tmp_path / 'metrics.json'}"]
