"""Fixtures of the motion tests."""
from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
IELC180 = REPO.parent / "shared" / "data" / "ground_motions" / "IELC180.AT2"


@pytest.fixture
def ielc180() -> Path:
    """The PEER El Centro 1940 record; a missing file fails the test (it is never skipped)."""
    assert IELC180.is_file(), f"test record missing: {IELC180}"
    return IELC180
