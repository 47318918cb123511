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


def pytest_xdist_auto_num_workers(config):
    """``-n auto`` (the default, pyproject.toml): one worker per core, at most 4. The suite is
    CPU-bound; more workers than 4 would only multiply the memory of the compiled plants."""
    import os

    return max(1, min(len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1), 4))
