"""Private helper: reproducible additive white Gaussian noise."""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ris_twin.sensors.errors import SensorError

if TYPE_CHECKING:
    from numpy.typing import NDArray


def add_noise(name: str, signal: NDArray[np.float64], std: float,
              rng: np.random.Generator | int | None) -> NDArray[np.float64]:
    """signal + std * N(0, 1), drawn from ``rng`` (a Generator or an integer seed).

    Raises:
        SensorError: std < 0 or not finite; std > 0 without an rng (noise must be reproducible).
    """
    if isinstance(std, bool) or not isinstance(std, (int, float)) or not math.isfinite(std) or std < 0:
        raise SensorError(f"{name}.noise_std", std, "must be a finite number >= 0")
    if std == 0:
        return signal.copy()
    if rng is None:
        raise SensorError(f"{name}.rng", rng, "a Generator or an integer seed is required when noise_std > 0")
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    return signal + std * gen.standard_normal(signal.shape)
