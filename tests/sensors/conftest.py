"""Shared fixtures for the sensor tests."""
from __future__ import annotations

import pytest

from ris_twin.sensors import StringPotLayout

TESTS = [("single", "front-to-back"), ("single", "side-to-side"), ("ganged", "front-to-back"),
         ("ganged", "side-to-side")]


@pytest.fixture(params=TESTS, ids=[f"{c}-{d}" for c, d in TESTS])
def layout(request: pytest.FixtureRequest) -> StringPotLayout:
    """Each of the four thesis string-pot layouts."""
    config, direction = request.param
    return StringPotLayout.for_test(config, direction)
