"""``arreg restricted``: the JSON on stdout and a bad method list."""
import json

from arreg.app.cli import main


def test_cli_json_and_bad_methods(capsys):
    assert main(["restricted", "--train", "300", "--test", "60", "--methods", "lut", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert {(r["train"], r["test"]) for r in data["rows"]} == {(a, b) for a in ("human", "hmd") for b in ("human", "hmd")}
    assert main(["restricted", "--methods", "lut,nope"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("arreg: error: ") and "unknown or no method ['nope']" in err
