import pytest


@pytest.fixture
def sim():
    """A factory for sim backends that are closed after the test."""
    from armbt.drivers.sim import open_sim

    made = []

    def make(*args, **kwargs):
        backend = open_sim(*args, **kwargs)
        made.append(backend)
        return backend

    yield make
    for backend in made:
        backend.close()
