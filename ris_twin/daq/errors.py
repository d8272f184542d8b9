"""Errors of ris_twin.daq."""
from __future__ import annotations

from ris_twin.errors import RisTwinError

__all__ = ["DaqError"]


class DaqError(RisTwinError):
    """A bad channel map, a recording or a datagram stream that does not fit it.

    Reads like ``channels[3].quantity = 'dl_4' (msg_config/daq/thesis_11ch.yaml): must be one of ...``.
    """
