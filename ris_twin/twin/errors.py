"""Errors of ris_twin.twin."""
from __future__ import annotations

from ris_twin.errors import RisTwinError

__all__ = ["TwinError"]


class TwinError(RisTwinError):
    """A bad twin configuration or a malformed input block (wrong shapes, not bad samples).

    Bad *samples* (NaN, duplicate or out-of-order stamps, gaps) never raise: the engine reports
    them as ``health`` events. Reads like ``AlarmConfig.hysteresis = 1.5: must be in [0, 1)``.
    """
