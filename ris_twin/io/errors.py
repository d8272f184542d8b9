"""Errors of ris_twin.io: the topic contract, sample blocks, bags.

Each reads like the base, ``field = value (source): rule``, e.g.
``topics.table_motion.qos = 'fast' (msg_config/topics.yaml): unknown profile; known: latched, state, stream``.
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence

from ris_twin.errors import RisTwinError

__all__ = ["BagError", "BlockError", "ContractError", "IoError", "MissingTopicsError", "NotMcapError"]


class IoError(RisTwinError):
    """Base of every ris_twin.io error."""


class ContractError(IoError):
    """A bad topic contract (``topics.yaml``) or an unknown topic key."""


class BlockError(IoError):
    """A sample block (std_msgs/Float64MultiArray) whose layout breaks the block convention."""


class BagError(IoError):
    """An MCAP bag that cannot be written, read or recovered (names the file and, when known, the offset)."""


class MissingTopicsError(BagError):
    """The bag lacks topics a command needs; lists what it holds.

    Args:
        missing: the topic names needed and absent.
        present: topic name -> ROS type of what the bag holds.
        source: the bag path.
        purpose: what they were needed for (e.g. ``ris-twin analyze``).
    """

    def __init__(self, missing: Sequence[str], present: Mapping[str, str], source: str, purpose: str) -> None:
        have = ", ".join(f"{k} ({v})" for k, v in sorted(present.items())) or "nothing"
        super().__init__("topics", list(missing), f"missing from the bag, needed by {purpose}; the bag holds: {have}",
                         source)
        self.missing = tuple(missing)
        self.present = dict(present)


class NotMcapError(BagError):
    """A file that is not MCAP at all (empty, or no MCAP magic at its start): nothing to read or recover.

    Args:
        path: the file.
        size: its size in bytes.
        recovering: raised by ``bag recover`` (the message says nothing is recoverable).
    """

    def __init__(self, path: str, size: int, *, recovering: bool = False) -> None:
        what = "empty, 0 bytes" if size == 0 else f"{size} bytes without the MCAP magic at the start"
        rule = f"nothing recoverable: not an MCAP file ({what})" if recovering else f"is not an MCAP file ({what})"
        super().__init__("file", path, rule)
        self.size = size
