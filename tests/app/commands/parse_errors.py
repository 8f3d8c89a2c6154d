"""Option errors argparse refuses (issue 16 part 2): one shared check for every command's bounds tests."""
from __future__ import annotations

import pytest

from arreg.app.cli import main


def parse_error(argv: list[str], capsys) -> str:
    """The error line ``arreg argv`` ends with, once argparse has refused it with exit 2
    (before any input is read: the tests name inputs that do not exist)."""
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    return capsys.readouterr().err.splitlines()[-1]
