"""Output paths checked before any work: a command that will write a file or a folder calls
:func:`output_file` / :func:`output_folder` first, so a wrong ``-o`` costs nothing (no device
opened, no samples collected, nothing rendered) and reads as one line
``arreg: error: PATH: REASON`` with exit 2.

A file's folder must exist (as with ``cp``); a folder output may be new, its missing parents
are made by the command (``runs/pipeline``), and :func:`made_folder` removes what it made if the
command fails, so a failed run leaves no empty folder behind.
"""
from __future__ import annotations

import contextlib
import os
from pathlib import Path
from typing import Iterator

from arreg.calib.errors import InputError


def _writable_folder(path: Path, folder: Path) -> None:
    if not os.access(folder, os.W_OK | os.X_OK):
        raise InputError(path, None, f"cannot write: folder {str(folder)!r} is not writable")


def _first_existing(path: Path) -> Path:
    """The nearest ancestor of ``path`` that exists (``path`` itself included)."""
    probe = path
    while not probe.exists() and not probe.is_symlink() and probe != probe.parent:
        probe = probe.parent
    return probe


def output_file(path: str | os.PathLike) -> Path:
    """``path`` when a file may be written there (new, or an existing file we may replace)."""
    out = Path(path)
    if str(path) == "":
        raise InputError(None, "output", "empty path")
    if out.is_dir():
        raise InputError(out, None, "is a folder; a file name is wanted here")
    parent = out.parent
    if not parent.exists():
        above = _first_existing(parent)
        if above.exists() and not above.is_dir():
            raise InputError(out, None, f"{str(above)!r} is a file, not a folder")
        raise InputError(out, None, f"folder {str(parent)!r} does not exist")
    if not parent.is_dir():
        raise InputError(out, None, f"{str(parent)!r} is a file, not a folder")
    if out.exists() and not os.access(out, os.W_OK):
        raise InputError(out, None, "cannot write: the file is read-only")
    _writable_folder(out, parent)
    return out


def output_folder(path: str | os.PathLike, *, empty: bool = False) -> Path:
    """``path`` when a folder of results may be written there: an existing folder (empty, when
    ``empty``), or a new one whose nearest existing ancestor is a writable folder."""
    out = Path(path)
    if str(path) == "":
        raise InputError(None, "output", "empty path")
    if out.exists() and not out.is_dir():
        raise InputError(out, None, "is a file; a folder is wanted here")
    if out.is_dir():
        if empty and any(out.iterdir()):
            raise InputError(out, None, "is not empty: results go into a new or empty folder (nothing is overwritten)")
        _writable_folder(out, out)
        return out
    above = _first_existing(out.parent)
    if not above.is_dir():
        raise InputError(out, None, f"{str(above)!r} is a file, not a folder")
    _writable_folder(out, above)
    return out


@contextlib.contextmanager
def made_folder(path: str | os.PathLike) -> Iterator[Path]:
    """``with made_folder(out) as folder:`` makes ``out`` (and its missing parents) and, if the
    block raises, removes the folders it made, when nothing was written into them. What was
    there before is never touched."""
    out = Path(path)
    made = []
    probe = out
    while not probe.exists():
        made.append(probe)
        probe = probe.parent
    out.mkdir(parents=True, exist_ok=True)
    try:
        yield out
    except BaseException:
        for folder in made:  # deepest first
            with contextlib.suppress(OSError):
                folder.rmdir()  # only if empty
        raise


__all__ = ["output_file", "output_folder", "made_folder"]
