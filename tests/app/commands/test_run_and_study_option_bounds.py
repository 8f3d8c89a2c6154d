"""Counts, sizes, rates and tolerances of run, demo, capture, orientation, restricted, experiment
and emulate are refused while parsing (issue 16 part 2): exit 2, the option named with its
bound, before any input is read. Each case is a whole command line that would otherwise start work."""
from __future__ import annotations

import pytest

from arreg.app.cli import main
from .parse_errors import parse_error

HUGE = "99999999999999999999"

CASES = [
    # arreg run
    (["run", "--frames", "0"], "--frames: must be >= 1"),
    (["run", "--frames", HUGE], "--frames: must be <="),
    (["run", "--fps", "nan"], "--fps: must be a finite number"),
    (["run", "--fps", "0"], "--fps: must be > 0"),
    (["run", "--size", "64"], "--size: expected WIDTHxHEIGHT"),
    (["run", "--size", "100000x100000"], "--size: must be 64x48 .."),
    (["run", "--seed", "-1"], "--seed: must be >= 0"),
    (["run", "--latency", "inf"], "--latency: must be a finite number"),
    (["run", "--msaa", "-1"], "--msaa: must be >= 0"),
    (["run", "--motion-blur", "0"], "--motion-blur: must be >= 1"),
    (["run", "--dropout", "1:-1"], "--dropout: expected START:DURATION"),
    (["run", "--stills", "1,x"], "--stills: expected comma-separated frame indices"),
    # arreg demo
    (["demo", "--samples", HUGE], "--samples: must be <="),
    (["demo", "--frames", "-3"], "--frames: must be >= 1"),
    (["demo", "--workers", "0"], "--workers: must be >= 1"),
    # arreg capture
    (["capture", "--camera", "-1", "--port", "sim://", "-o", "x"], "--camera: must be >= 0"),
    (["capture", "--camera", "0", "--port", "sim://", "-o", "x", "--frames", "0"], "--frames: must be >= 1"),
    (["capture", "--camera", "0", "--port", "sim://", "-o", "x", "--fps", "-30"], "--fps: must be > 0"),
    (["capture", "--camera", "0", "--port", "sim://", "-o", "x", "--timeout", "nan"], "--timeout: must be a finite"),
    # arreg orientation
    (["orientation", "study", "--per-axis", "0"], "--per-axis: must be >= 1"),
    (["orientation", "study", "--az-step", "0"], "--az-step: must be >= 1"),
    (["orientation", "study", "--rolls=-40,x"], "--rolls: expected comma-separated angles"),
    (["orientation", "compare", "--train", "9"], "--train: must be >= 10"),
    (["orientation", "compare", "--test", HUGE], "--test: must be <="),
    (["orientation", "budget", "--budgets", "5,100"], "--budgets: expected comma-separated sample counts"),
    # arreg restricted, experiment
    (["restricted", "--train", HUGE], "--train: must be <="),
    (["restricted", "--test", "0"], "--test: must be >= 1"),
    (["experiment", "dependent", "--samples", "-1"], "--samples: must be >= 10"),
    (["experiment", "dependent", "--test-samples", "0"], "--test-samples: must be >= 1"),
    # arreg emulate
    (["emulate", "fob", "--link", "x", "--birds", "0"], "--birds: must be >= 1"),
    (["emulate", "fob", "--link", "x", "--drop", "1.5"], "--drop: must be <= 1"),
    (["emulate", "fob", "--link", "x", "--corrupt", "nan"], "--corrupt: must be a finite number"),
    (["emulate", "fob", "--link", "x", "--stall", "1:0"], "--stall: expected START:DURATION"),
    (["emulate", "fob", "--link", "x", "--baud", "-1"], "--baud: must be >= 0"),
    (["emulate", "plus", "--port", "70000"], "--port: must be <= 65535"),
    (["emulate", "plus", "--jitter", "1"], "--jitter: must be < 1"),
    (["emulate", "plus", "--em-rate", "0"], "--em-rate: must be > 0"),
    (["emulate", "plus", "--volume", "1,2,3"], "--volume: expected 6 comma-separated"),
]


@pytest.mark.parametrize("argv,message", CASES, ids=[" ".join(a[:3]) for a, _ in CASES])
def test_bad_numbers_are_refused_while_parsing(argv, message, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert f"argument {message}" in parse_error(argv, capsys)
    assert list(tmp_path.iterdir()) == []  # nothing written


@pytest.mark.parametrize("argv,option", [
    (["orientation", "compare", "--methods", "bogus", "--lab", "no-such-lab"], "--methods"),
    (["restricted", "--methods", "bogus", "--lab", "no-such-lab"], "--methods"),
    (["emulate", "fob", "--link", "LINK", "--birds", "14", "--lab", "no-such-lab"], "--birds"),
    (["emulate", "plus", "--move", "0.9,0.4", "--lab", "no-such-lab"], "--move"),
])
def test_option_checks_name_the_option_before_the_lab_is_read(argv, option, tmp_path, capsys):
    argv = [str(tmp_path / "fob") if a == "LINK" else a for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"arreg: error: {option}: ") and "no-such-lab" not in err, err
