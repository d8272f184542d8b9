"""CSV/TSV with a header row: the column names and an (n, c) float array, every bad line named.

The delimiter is sniffed from the header and the first data line among ``,`` ``\\t`` ``;`` (then
``|`` and a blank). Lines starting with ``#`` before the header and blank lines are skipped. Values
are parsed by ``numpy.loadtxt`` (C speed); when it fails, the lines are scanned again in Python to
name the first bad one: its row (1 = the first data row) and its line in the file.
"""
from __future__ import annotations

import csv
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ris_twin.daq.errors import DaqError
from ris_twin.motion import Printed, printed_precision

if TYPE_CHECKING:
    from numpy.typing import NDArray

__all__ = ["Delimited", "load_delimited"]

_DELIMS = {",": "comma", "\t": "tab", ";": "semicolon", "|": "bar", " ": "blank"}


class Delimited:
    """A parsed file: ``delimiter``, ``names`` (c,), ``data`` (n, c), ``lines`` (n,), the 1-based
    file line of each data row, and ``texts`` (n,), the data rows as read."""

    def __init__(self, delimiter: str, names: list[str], data: NDArray[np.float64], lines: NDArray[np.int64],
                 texts: list[str] | None = None) -> None:
        self.delimiter, self.names, self.data, self.lines = delimiter, names, data, lines
        self.texts = texts or []

    def printed(self, j: int) -> Printed:
        """How column ``j`` is printed (its decimals and significant digits, read from the text), for
        the uniform-time rule of :mod:`ris_twin.motion.timebase`."""
        return printed_precision(_split(line, self.delimiter)[j].strip('"') for line in self.texts)

    @property
    def delimiter_name(self) -> str:
        """``comma``, ``tab``, ..."""
        return _DELIMS.get(self.delimiter, repr(self.delimiter))

    def row(self, i: int) -> str:
        """``row 57 (line 58)`` for the 0-based data row ``i``."""
        return f"row {i + 1} (line {int(self.lines[i])})"


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _sniff(sample: list[str]) -> str:
    try:
        return csv.Sniffer().sniff("\n".join(sample), delimiters=",\t;|").delimiter
    except csv.Error:
        head = sample[0]
        return next((d for d in ",\t;|" if d in head), " ")


def _split(line: str, delim: str) -> list[str]:
    if delim == " ":
        return line.split()
    return [f.strip() for f in next(csv.reader([line], delimiter=delim))]


def load_delimited(path: Path) -> Delimited:
    """Read a delimited text file with a header row.

    Raises:
        DaqError: unreadable; no header row (the first line is all numbers), a column without a name
            or named twice; a line with more or fewer fields than the header, an empty field or a
            value that is not a number (naming the column, the row and the line).
    """
    src = str(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as exc:
        raise DaqError("recording", src, f"is not UTF-8 text (byte {exc.start}): a CSV/TSV file is expected") from None
    except OSError as exc:
        raise DaqError("recording", src, f"cannot be read ({exc.strerror or exc})") from None
    lines = text.splitlines()
    body = [(i + 1, ln) for i, ln in enumerate(lines) if ln.strip() and not ln.lstrip().startswith("#")]
    if not body:
        raise DaqError("recording", src, "holds no header row and no data")
    (head_no, head), rows = body[0], body[1:]
    delim = _sniff([head] + [ln for _n, ln in rows[:1]])
    names = [n.strip().strip('"').strip("'").strip() for n in _split(head, delim)]
    if all(_is_number(n) for n in names):
        raise DaqError(f"line {head_no}", head[:60], "must be a header row naming the columns (time, then the "
                       "channel names of the map), not numbers", src)
    for j, n in enumerate(names):
        if not n:
            raise DaqError(f"column {j + 1} (line {head_no})", n, "has no name in the header row", src)
        if names.index(n) != j:
            raise DaqError(f"column {j + 1} (line {head_no})", n, f"is named twice (also column {names.index(n) + 1})",
                           src)
    if not rows:
        raise DaqError("recording", src, "has a header row but no data rows")
    line_no = np.array([n for n, _ln in rows], dtype=np.int64)
    texts = [ln for _n, ln in rows]
    try:
        data = np.loadtxt(texts, delimiter=None if delim == " " else delim, ndmin=2, dtype=np.float64,
                          comments=None, quotechar='"')
    except ValueError:
        _scan(texts, line_no, names, delim, src)
        raise DaqError("recording", src, "could not be parsed as numbers") from None
    if data.shape[1] != len(names):
        _scan(texts, line_no, names, delim, src)
    return Delimited(delim, names, data, line_no, texts)


def _scan(texts: list[str], line_no: NDArray[np.int64], names: list[str], delim: str, src: str) -> None:
    """Raise the error of the first bad line."""
    for i, line in enumerate(texts):
        fields = _split(line, delim)
        where = f"row {i + 1} (line {int(line_no[i])})"
        if len(fields) != len(names):
            raise DaqError(where, line[:60], f"has {len(fields)} fields, the header {len(names)}: every row needs "
                           "one value per column (are the columns of unequal length?)", src)
        for name, f in zip(names, fields):
            if not f:
                raise DaqError(f"column {name!r} {where}", f, "is empty: every row needs one value per column "
                               "(does this column end before the others?)", src)
            if not _is_number(f.strip('"')):
                raise DaqError(f"column {name!r} {where}", f, "is not a number", src)
