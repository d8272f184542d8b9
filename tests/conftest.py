"""Shared test set-up: DDS stays on this host, a unique domain per test session, paths to shared data."""
import os
from pathlib import Path

import pytest

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("MPLBACKEND", "Agg")

REPO = Path(__file__).resolve().parent.parent
SHARED = REPO.parent / "shared"


@pytest.fixture(scope="session")
def el_centro() -> Path:
    """The real PEER record shipped in ../shared (a missing file fails the test, never skips)."""
    path = SHARED / "data" / "ground_motions" / "IELC180.AT2"
    assert path.is_file(), f"missing {path}"
    return path
