"""Short records for fast sweeps."""
from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from ris_twin.motion.ground_motion import GroundMotion
from ris_twin.motion.synthetic import write_csv
from ris_twin.study import add_sweep_arguments, load_motions


@pytest.fixture(scope="session")
def short_records(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder with two 8-s records cut from the VERTEQ-II-like record (strong part)."""
    folder = tmp_path_factory.mktemp("records")
    m = load_motions("verteq2")[0]
    n = int(8.0 / m.dt)
    start = int(4.0 / m.dt)
    write_csv(GroundMotion(m.ag[start:start + n], m.dt, "a", "test"), folder / "rec_a.csv")
    write_csv(GroundMotion(0.7 * m.ag[start + n:start + 2 * n], m.dt, "b", "test"), folder / "rec_b.csv")
    return folder


@pytest.fixture()
def sweep_parser() -> argparse.ArgumentParser:
    return add_sweep_arguments(argparse.ArgumentParser(prog="ris-twin sweep"))
