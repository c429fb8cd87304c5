"""Fixtures of the io tests: a real stone from the embedded dataset."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def stone():
    """A real stone (embedded dataset), as checked by grainshape."""
    from grainshape.datasets import stones

    return stones()[3]
