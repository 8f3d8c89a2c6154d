"""Output paths are checked before work (app/commands/outputs.py) and argparse types bound numbers."""
from __future__ import annotations

import argparse
import os

import pytest

from arreg.app.commands.arg_types import count, positive, real
from arreg.app.commands.outputs import made_folder, output_file, output_folder
from arreg.calib.errors import InputError


def test_output_file_accepts_new_and_existing_files(tmp_path):
    assert output_file(tmp_path / "new.csv") == tmp_path / "new.csv"
    (tmp_path / "old.csv").write_text("x")
    assert output_file(tmp_path / "old.csv") == tmp_path / "old.csv"


@pytest.mark.parametrize("case, reason", [
    ("folder", "is a folder"), ("under_file", "is a file, not a folder"),
    ("deep_under_file", "is a file, not a folder"), ("missing_parent", "does not exist")])
def test_output_file_refuses(tmp_path, case, reason):
    (tmp_path / "d").mkdir()
    (tmp_path / "f.csv").write_text("x")
    path = {"folder": tmp_path / "d", "under_file": tmp_path / "f.csv" / "x.npz",
            "deep_under_file": tmp_path / "f.csv" / "a" / "x.npz", "missing_parent": tmp_path / "nope" / "x.npz"}[case]
    with pytest.raises(InputError, match=reason) as info:
        output_file(path)
    assert str(info.value).startswith(str(path)) and "\n" not in str(info.value)


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write anywhere")
def test_output_file_refuses_read_only_folder(tmp_path):
    (tmp_path / "ro").mkdir(mode=0o500)
    with pytest.raises(InputError, match="not writable"):
        output_file(tmp_path / "ro" / "x.csv")


def test_output_folder(tmp_path):
    assert output_folder(tmp_path / "a" / "b") == tmp_path / "a" / "b"   # parents may be made
    (tmp_path / "f").write_text("x")
    with pytest.raises(InputError, match="is a file; a folder is wanted"):
        output_folder(tmp_path / "f")
    with pytest.raises(InputError, match="is a file, not a folder"):
        output_folder(tmp_path / "f" / "run")
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("x")
    assert output_folder(tmp_path / "full") == tmp_path / "full"
    with pytest.raises(InputError, match="not empty"):
        output_folder(tmp_path / "full", empty=True)
    assert not (tmp_path / "a").exists()  # checking makes nothing


def test_made_folder_removes_only_what_it_made_and_left_empty(tmp_path):
    with pytest.raises(RuntimeError), made_folder(tmp_path / "a" / "b"):
        raise RuntimeError("the run failed")
    assert not (tmp_path / "a").exists()
    with pytest.raises(RuntimeError), made_folder(tmp_path / "c") as folder:
        (folder / "partial.csv").write_text("kept: written before the failure")
        raise RuntimeError
    assert (tmp_path / "c" / "partial.csv").exists()
    with made_folder(tmp_path / "ok") as folder:
        pass
    assert folder.is_dir()


def test_number_types_name_their_bounds():
    assert count(1, 10)("3") == 3
    for text, message in [("0", "must be >= 1, got 0"), ("11", "must be <= 10, got 11"), ("1.5", "expected an integer")]:
        with pytest.raises(argparse.ArgumentTypeError, match=message):
            count(1, 10)(text)
    assert positive("0.05") == 0.05
    for text, message in [("0", "must be > 0"), ("-1", "must be > 0"), ("nan", "finite"), ("inf", "finite"), ("x", "expected a number")]:
        with pytest.raises(argparse.ArgumentTypeError, match=message):
            positive(text)
    with pytest.raises(argparse.ArgumentTypeError, match="must be <= 1"):
        real(0, 1)("2")


def test_argparse_reports_the_option(capsys):
    parser = argparse.ArgumentParser(prog="arreg lut build")
    parser.add_argument("--sigma", type=positive)
    with pytest.raises(SystemExit) as info:
        parser.parse_args(["--sigma", "0"])
    assert info.value.code == 2
    assert "argument --sigma: must be > 0, got 0" in capsys.readouterr().err


def test_cli_turns_an_unforeseen_filesystem_error_into_one_line(monkeypatch, capsys, tmp_path):
    from arreg.app import cli
    from arreg.app.commands import lut

    def boom(args):
        raise IsADirectoryError(21, "Is a directory", str(tmp_path))
    monkeypatch.setattr(lut, "_build", boom)
    assert cli.main(["lut", "build", "x.csv", "-o", "y.npz"]) == 2
    err = capsys.readouterr().err
    assert err == f"arreg: error: {tmp_path}: Is a directory\n"
