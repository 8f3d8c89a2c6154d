"""One GL context for the session, its error flag checked around every test (moderngl's pattern)."""
import pytest

from app.render.context import create_context


@pytest.fixture(scope="session")
def ctx():
    context = create_context()
    yield context
    context.release()


@pytest.fixture(autouse=True)
def gl_error_check(request):
    if "ctx" not in request.fixturenames:
        yield
        return
    context = request.getfixturevalue("ctx")
    assert context.error == "GL_NO_ERROR"
    yield
    assert context.error == "GL_NO_ERROR"
