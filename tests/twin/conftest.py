"""Shared fixtures of the twin tests: small, fast runs (1024 Hz) and a clock that never overruns."""
from __future__ import annotations

import numpy as np
import pytest

from ris_twin.model import load_preset
from ris_twin.motion import GroundMotion, pulse
from ris_twin.twin import InputBlock, SyntheticTest, TwinConfig, TwinEngine, synthetic_test

RATE = 1024.0
DT = 1.0 / RATE


def still_clock() -> float:
    """A wall clock that never advances: no overrun events in deterministic tests."""
    return 0.0


def sine_burst(amp: float, freq: float = 1.0, cycles: int = 3, duration: float = 6.0, dt: float = DT) -> GroundMotion:
    """A smooth (Hann-windowed) sine burst of peak ``amp`` (m/s^2)."""
    t = np.arange(int(round(duration / dt)) + 1) * dt
    t_b = cycles / freq
    win = np.where(t < t_b, 0.5 * (1 - np.cos(2 * np.pi * t / t_b)), 0.0)
    return GroundMotion(amp * win * np.sin(2 * np.pi * freq * t), dt, "burst", "test")


def engine(cfg: TwinConfig) -> TwinEngine:
    return TwinEngine(cfg, clock=still_clock)


def table_block(t: np.ndarray, a: np.ndarray) -> InputBlock:
    return InputBlock(t, np.zeros((len(t), 2)), a)


@pytest.fixture(scope="session")
def single():  # type: ignore[no-untyped-def]
    return load_preset("single")


@pytest.fixture(scope="session")
def impact_test(single) -> SyntheticTest:  # type: ignore[no-untyped-def]
    """Single cabinet, side-to-side pulse (0.2 m at 0.9 m/s): the balls pass the lip near 1.74 s."""
    return synthetic_test(single, pulse(disp=0.2, vel=0.9, duration=4.0), 90.0, rate_hz=RATE)


@pytest.fixture(scope="session")
def moderate_test(single) -> SyntheticTest:  # type: ignore[no-untyped-def]
    """Single cabinet, side-to-side 0.6 m/s^2 sine burst: a_max well below 0.25 g, no impact."""
    return synthetic_test(single, sine_burst(0.6), 90.0, rate_hz=RATE)
