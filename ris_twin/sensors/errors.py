"""Errors of ris_twin.sensors."""
from __future__ import annotations

from ris_twin.errors import RisTwinError

__all__ = ["SensorError"]


class SensorError(RisTwinError):
    """A bad sensor layout, a bad sensor array, or string lengths no platform pose can produce.

    Reads like ``StringPotLayout.separation = -0.61: must be > 0``.
    """
