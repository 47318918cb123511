import pytest

from oculomotor_env.plant import Plant


@pytest.fixture(scope="session")
def shared_plant():
    """One compiled default plant for read-mostly tests (reset it before use)."""
    return Plant()


@pytest.fixture
def plant(shared_plant):
    shared_plant.reset()
    return shared_plant
