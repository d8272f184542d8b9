"""Loading direction in table axes (DESIGN.md: 0 deg = front-to-back = Y_t, 90 deg = X_t)."""
from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ris_twin.motion.errors import MotionError

__all__ = ["parse_direction", "direction_vector", "components"]

_NAMED = {"front-to-back": 0.0, "side-to-side": 90.0}


def parse_direction(text: str, option: str = "--direction") -> float:
    """The loading direction in degrees from ``front-to-back``, ``side-to-side`` or a number.

    Args:
        text: ``front-to-back`` (0), ``side-to-side`` (90) or degrees such as ``30.5``.
        option: the option name used in errors.

    Raises:
        MotionError: anything else (names ``option``).
    """
    key = text.strip().lower()
    if key in _NAMED:
        return _NAMED[key]
    try:
        deg = float(key)
    except ValueError:
        deg = math.nan
    if not math.isfinite(deg):
        raise MotionError(option, text, "must be 'front-to-back', 'side-to-side' or a finite angle "
                          "in degrees") from None
    return deg


def direction_vector(deg: float) -> NDArray[np.float64]:
    """Unit vector (x, y) in table axes, (sin phi, cos phi): 0 deg -> (0, 1), 90 deg -> (1, 0)."""
    phi = math.radians(deg)
    vec = np.array([math.sin(phi), math.cos(phi)])
    vec[np.abs(vec) < 1e-15] = 0.0  # exact zeros at multiples of 90 deg
    return vec


def components(ag: NDArray[np.float64], deg: float) -> NDArray[np.float64]:
    """Table-axis components [ag_x, ag_y] of a 1-D acceleration along ``deg``, shape (n, 2)."""
    return np.outer(np.asarray(ag, dtype=np.float64), direction_vector(deg))
