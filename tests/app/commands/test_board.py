"""``arreg board print`` through the command line: summary and --json, paper fitting, refusals before work."""
import json
import re

import pytest

from arreg.app.board.layout import PAPERS_MM
from arreg.app.cli import main
from arreg.app.commands.board import PAPER_NAMES
from tests.app.board.conftest import write_board
from .parse_errors import parse_error


def test_paper_names_are_the_layouts():
    assert PAPER_NAMES == tuple(PAPERS_MM)


@pytest.mark.parametrize("ext", ["pdf", "svg", "png"])
def test_packaged_board_prints_one_summary_line(tmp_path, capsys, ext):
    out = tmp_path / f"board.{ext}"
    assert main(["board", "print", "-o", str(out), "--dpi", "100"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"{out}: board 480 x 360 mm (6 tags) on a 510 x 415 mm page")
    assert "print at 100 %" in lines[0] and out.stat().st_size > 0
    assert [p.name for p in tmp_path.iterdir()] == [out.name]  # no temporary left beside it


def test_json_says_what_was_written(tmp_path, capsys):
    toml = write_board(tmp_path)
    out = tmp_path / "small.png"
    assert main(["board", "print", "--fixture", str(toml), "-o", str(out), "--paper", "a4", "--dpi", "72",
                 "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert (r["format"], r["paper"], r["orientation"], r["page_w_mm"], r["page_h_mm"]) == ("png", "a4", "portrait",
                                                                                        210, 297)
    assert r["tag_ids"] == [7, 11] and r["dpi"] == 72 and r["pixels"] == [595, 842]
    assert r["fixture"] == str(toml) and len(r["fixture_sha256"]) == 64


def test_wide_board_says_landscape(tmp_path, capsys):
    toml = write_board(tmp_path, w=0.25, h=0.15)
    assert main(["board", "print", "--fixture", str(toml), "-o", str(tmp_path / "w.pdf"), "--paper", "a4"]) == 0
    assert "on a4 landscape (297 x 210 mm)" in capsys.readouterr().out


def test_packaged_board_does_not_fit_a4(tmp_path, capsys):
    out = tmp_path / "board.pdf"
    assert main(["board", "print", "-o", str(out), "--paper", "a4"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith("arreg: error: ")
    assert "board 480 x 360 mm" in err and "a4 210 x 297 mm" in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("name, match", [
    ("board.jpg", "unknown output format '.jpg'"),
    ("board", r"unknown output format '\(no extension\)'"),
    ("missing/board.pdf", "folder .* does not exist"),
    (".", "is a folder; a file name is wanted here"),
])
def test_bad_output_is_refused_before_any_work(tmp_path, capsys, monkeypatch, name, match):
    import arreg.app.board.printing as printing

    def no_work(*args, **kwargs):
        raise AssertionError("the fixture was read before the output was checked")

    monkeypatch.setattr(printing, "load_fixture", no_work)
    assert main(["board", "print", "-o", str(tmp_path / name)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert re.search(match, err)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("args, match", [
    (["--fixture", "nope.toml"], "nope.toml"),  # --dpi and --margin: test_numeric_options_are_bounded_at_parse_time
])
def test_bad_options_are_one_line_errors(tmp_path, capsys, args, match):
    assert main(["board", "print", "-o", str(tmp_path / "b.png"), *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and match in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("argv, message", [
    (["board", "print", "-o", "b.png", "--dpi", "0"], "argument --dpi: must be >= 50, got 0"),
    (["board", "print", "-o", "b.png", "--dpi", "100000"], "argument --dpi: must be <= 1200"),
    (["board", "print", "-o", "b.pdf", "--margin", "-1"], "argument --margin: must be >= 0"),
])
def test_numeric_options_are_bounded_at_parse_time(argv, message, capsys):
    """Issue 16 part 2: a count or number out of range is refused by argparse, naming the option,
    before any input is read (the inputs named here do not exist)."""
    assert message in parse_error(argv, capsys)


def test_the_command_s_dpi_range_is_the_printer_s():
    from arreg.app.board.printing import DPI_RANGE
    from arreg.app.commands import board

    assert board.DPI_RANGE == DPI_RANGE
