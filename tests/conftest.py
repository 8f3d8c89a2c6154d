import numpy as np
import pytest


@pytest.fixture
def rng():
    return np.random.default_rng(0)


@pytest.fixture(scope="session")
def ctx():
    """One GL context for the whole session (moderngl's own test pattern)."""
    from arreg.app.render.context import create_context

    context = create_context()
    yield context
    context.release()


@pytest.fixture(autouse=True)
def gl_error_check(request):
    """Tests that use the GL context leave it without an error flag, before and after."""
    if "ctx" not in request.fixturenames:
        yield
        return
    context = request.getfixturevalue("ctx")
    assert context.error == "GL_NO_ERROR"
    yield
    assert context.error == "GL_NO_ERROR"


# --- reliability campaigns (the README's Reliability) ---------------------------------------------
# Tests marked `reliability` take their size from the campaign: `make test` runs the test scale,
# `make reliability` (ARREG_CAMPAIGN=full) the long campaign. Each records the figures it measured;
# they are printed at the end of the run and, with ARREG_FIGURES_DIR, written to figures.json there.

_FIGURES: dict[str, dict] = {}


class Campaign:
    """Size and figure sink of a reliability campaign."""

    def __init__(self, full: bool):
        self.full = full

    def size(self, test: int, full: int) -> int:
        """Number of cases: `test` under make test, `full` under make reliability."""
        return full if self.full else test

    def record(self, name: str, **figures) -> None:
        """Keep the figures a campaign measured (JSON-serialisable values), under `name`."""
        _FIGURES[name] = {"scale": "full" if self.full else "test", **figures}


@pytest.fixture(scope="session")
def campaign():
    import os

    return Campaign(os.environ.get("ARREG_CAMPAIGN", "test") == "full")


def pytest_terminal_summary(terminalreporter):
    import json
    import os
    from pathlib import Path

    if not _FIGURES:
        return
    terminalreporter.section("reliability figures")
    for name, figures in sorted(_FIGURES.items()):
        terminalreporter.write_line(f"{name}: {json.dumps(figures, sort_keys=True)}")
    out_dir = os.environ.get("ARREG_FIGURES_DIR")
    if out_dir:
        path = Path(out_dir) / "figures.json"
        path.parent.mkdir(parents=True, exist_ok=True)
        merged = json.loads(path.read_text()) if path.exists() else {}
        merged.update(_FIGURES)
        tmp = path.with_suffix(".json.tmp")
        tmp.write_text(json.dumps(merged, indent=2, sort_keys=True) + "\n")
        tmp.replace(path)
        terminalreporter.write_line(f"figures written to {path}")
