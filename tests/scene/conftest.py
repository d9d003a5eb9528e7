"""The scene tests' set-up: the mesh decomposition cache shared between the test files (CoACD
on the mug costs a few seconds once, not once per test)."""

import pytest

from tests.helpers import SHARED_CACHE


@pytest.fixture(autouse=True)
def shared_cache(monkeypatch):
    """MJXGRASP_CACHE -> one cache for every mesh test (and its worker processes), so that a
    mesh decomposed by one test file is not decomposed again by the next."""
    monkeypatch.setenv("MJXGRASP_CACHE", SHARED_CACHE)
