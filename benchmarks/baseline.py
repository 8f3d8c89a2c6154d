"""The revision the redesign of the house is measured against, checked out beside this one.

``BASELINE_REV`` is main before the commands, the pipeline sources and the readings were
rebuilt and the code moved under the ``arreg`` namespace (its packages are top-level ``app``,
``calib``, ``tracking``). Benchmarks run it in its own processes with ``PYTHONPATH`` set to its
checkout, alternated with the current tree in the same run.
"""
from __future__ import annotations

import os
import subprocess
from pathlib import Path

BASELINE_REV = "a3f60cb"
HERE = Path(__file__).resolve().parent


def baseline_tree(rev: str = BASELINE_REV) -> Path:
    """A detached git worktree of ``rev`` under benchmarks/out (made once, reused)."""
    tree = HERE / "out" / f"baseline-{rev}"
    if not (tree / "app").is_dir():
        tree.parent.mkdir(parents=True, exist_ok=True)
        subprocess.run(["git", "-C", str(HERE.parent), "worktree", "add", "--force", "--detach", str(tree), rev],
                       check=True, capture_output=True)
    return tree


def baseline_env(tree: Path) -> dict[str, str]:
    """The environment that makes ``tree``'s top-level packages the ones imported."""
    return dict(os.environ, PYTHONPATH=str(tree))
