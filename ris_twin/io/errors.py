"""Errors of ris_twin.io: the topic contract, sample blocks, bags.

Each reads like the base, ``field = value (source): rule``, e.g.
``topics.table_motion.qos = 'fast' (msg_config/topics.yaml): unknown profile; known: latched, state, stream``.
"""
from __future__ import annotations

from ris_twin.errors import RisTwinError

__all__ = ["BagError", "BlockError", "ContractError", "IoError"]


class IoError(RisTwinError):
    """Base of every ris_twin.io error."""


class ContractError(IoError):
    """A bad topic contract (``topics.yaml``) or an unknown topic key."""


class BlockError(IoError):
    """A sample block (std_msgs/Float64MultiArray) whose layout breaks the block convention."""


class BagError(IoError):
    """An MCAP bag that cannot be written, read or recovered (names the file and, when known, the offset)."""
