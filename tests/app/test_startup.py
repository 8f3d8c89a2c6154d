"""``arreg CMD --help`` stays instant: configuring any command imports no heavy library.

The deterministic proxy for the start-up time (``benchmarks/bench_startup.py`` measures the
time itself): in a fresh interpreter, ``build_parser([name])`` (what ``arreg name --help`` and
an argument error run) leaves none of the heavy libraries in ``sys.modules``.
"""
import subprocess
import sys

import pytest

from arreg.app.cli import COMMANDS

HEAVY = ("numpy", "scipy", "cv2", "numba", "moderngl", "matplotlib", "rich")


def _heavy_after_configuring(argv: list[str]) -> list[str]:
    code = ("import sys\nfrom arreg.app.cli import build_parser\n"
            f"build_parser({argv!r})\nprint(' '.join(m for m in {HEAVY!r} if m in sys.modules))")
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()


@pytest.mark.parametrize("name", list(COMMANDS))
def test_configuring_a_command_imports_nothing_heavy(name):
    assert _heavy_after_configuring([name]) == []


def test_the_command_list_imports_nothing_heavy():
    assert _heavy_after_configuring([]) == []
