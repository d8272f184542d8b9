"""Errors of ris_twin.viz (one base, :class:`VizError`, under ``RisTwinError``)."""
from __future__ import annotations

from collections.abc import Mapping, Sequence

from ris_twin.errors import RisTwinError

__all__ = ["MissingTopicsError", "VizError"]


class VizError(RisTwinError):
    """A bag or option the viewer/analyser cannot use; names the field, value and source."""


class MissingTopicsError(VizError):
    """The bag lacks topics the command needs.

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
