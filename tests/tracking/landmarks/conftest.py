import pytest

from app.render.context import create_context


@pytest.fixture(scope="session")
def ctx():
    context = create_context()
    yield context
    context.release()
