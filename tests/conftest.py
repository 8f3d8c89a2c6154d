import numpy as np
import pytest


@pytest.fixture
def rng():
    return np.random.default_rng(0)


@pytest.fixture(scope="session")
def ctx():
    """One GL context for the whole session (moderngl's own test pattern)."""
    from app.render.context import create_context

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
