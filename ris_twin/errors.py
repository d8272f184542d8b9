"""The one error base of ris_twin.

Every error names what was wrong and where: ``field`` (a dotted name such as
``PlatformParams.bowl_radius``), the offending ``value``, the ``source`` (a file, a topic, a
command-line option) and the rule it broke. Subpackages subclass it in their own ``errors.py``.
"""
from __future__ import annotations

from typing import Any


class RisTwinError(Exception):
    """Base of all ris_twin errors.

    Args:
        field: what was wrong, e.g. ``PlatformParams.n_cabinets`` or ``line 7``.
        value: the offending value (shown with repr).
        rule: the rule it broke, e.g. ``must be an integer in [1, 16]``.
        source: where it came from (file path, topic, option), optional.
    """

    def __init__(self, field: str, value: Any, rule: str, source: str | None = None) -> None:
        self.field = field
        self.value = value
        self.rule = rule
        self.source = source
        where = f" ({source})" if source else ""
        super().__init__(f"{field} = {value!r}{where}: {rule}")


class RisTwinWarning(UserWarning):
    """Base of the warnings ris_twin gives a user (one line each; the CLI prints them as
    ``ris-twin COMMAND: warning: ...``)."""


def one_line(exc: BaseException) -> str:
    """An unexpected exception as one line for a user: type, message and where it was raised
    (``file.py:123 in func``), never a traceback."""
    import traceback

    frames = traceback.extract_tb(exc.__traceback__)
    where = f" ({frames[-1].filename.rsplit('/', 1)[-1]}:{frames[-1].lineno} in {frames[-1].name})" if frames else ""
    return f"{type(exc).__name__}: {exc}{where}"
