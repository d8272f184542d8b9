"""Recorded ground motions: PEER AT2 (in g) and two-column CSV files.

Every malformed file raises ``MotionError`` with ``field`` = ``line N`` and ``source`` = the file.

Units: the header decides. An AT2 file is in g. A CSV acceleration column is in m/s^2 (``ag``, or any
name) unless its name ends in ``_g`` (``ag_g``: g). No other unit is read (a record in cm/s^2 must be
converted). A peak implausible for the unit the header names gets one :class:`MotionWarning` line
naming the likely unit and the header to use: a PGA below 0.01 m/s^2 (``ag``: likely g), above 20 g
(``ag_g``: likely m/s^2; ``ag`` or AT2: likely cm/s^2). The time column follows the uniform-time rule
of :mod:`ris_twin.motion.timebase` (every step the mean step to within one ULP of the printed digits,
or 1e-3 of the step).
"""
from __future__ import annotations

import math
import re
import warnings
from pathlib import Path

import numpy as np

from ris_twin.motion.errors import MotionError, MotionWarning
from ris_twin.motion.ground_motion import G, GroundMotion
from ris_twin.motion.timebase import check_uniform, printed_precision

__all__ = ["load_record", "read_at2", "read_csv"]

_NUM = r"([-+]?(?:\d+\.?\d*|\.\d+)(?:[EeDd][-+]?\d+)?)"
# NGA style: "NPTS=  4000, DT= .01000 SEC" (also "NPTS= 4000, DT= 0.0100 SEC," and lower case)
_HDR_NGA = re.compile(
    r"^\s*NPTS\s*=\s*(\d+)\s*[, ]\s*DT\s*=\s*" + _NUM + r"\s*(?:SEC\w*)?\s*,?\s*$", re.IGNORECASE)
# old PEER style: "4164 0.0100 NPTS, DT"
_HDR_OLD = re.compile(r"^\s*(\d+)\s*,?\s+" + _NUM + r"\s+NPTS\s*,\s*DT\b.*$", re.IGNORECASE)
MIN_PGA = 0.01
"""A PGA below this (m/s^2) is implausible for m/s^2 (a record in g under an m/s^2 header)."""
MAX_PGA_G = 20.0
"""A PGA above this (g) is implausible for any record (the next unit down: m/s^2 for g, cm/s^2 for m/s^2)."""
_INSTEAD = "give the step instead: write it as a PEER AT2 file (an 'NPTS= n, DT= dt SEC' header, values in g)"


def _check_units(ag: np.ndarray, column: str, unit: str, src: str) -> None:
    """Warn (one line) when the peak of ``ag`` (m/s^2) is implausible for ``unit`` (``g`` or ``m/s^2``)."""
    pga = float(np.max(np.abs(ag)))
    peak = f"{pga / G:.4g} g" if unit == "g" else f"{pga:.4g} m/s^2 ({pga / G:.4g} g)"
    if unit == "m/s^2" and pga < MIN_PGA:
        why = f"below {MIN_PGA:g} m/s^2: if the values are in g, name the column '{column}_g'"
    elif pga > MAX_PGA_G * G:
        why = (f"above {MAX_PGA_G:g} g: if the values are in m/s^2, name the column '{column.removesuffix('_g')}'"
               if column.lower().endswith("_g") else
               f"above {MAX_PGA_G:g} g: if the values are in cm/s^2 (gal), divide them by 100 (m/s^2, '{column}') "
               "or by 980.665 (g, 'ag_g' in a CSV)")
    else:
        return
    warnings.warn(f"{src}: the {column!r} column is read in {unit} (its header) and peaks at {peak}, {why}",
                  MotionWarning, stacklevel=3)


def _read_lines(path: Path) -> list[str]:
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise MotionError("file", str(path), f"cannot be read: {exc.strerror}") from None
    if not text.strip():
        raise MotionError("line 1", "", "file is empty", str(path))
    return text.splitlines()


def _number(tok: str, line_no: int, src: str) -> float:
    try:
        val = float(tok.replace("D", "E").replace("d", "e"))
    except ValueError:
        raise MotionError(f"line {line_no}", tok, "must be a number", src) from None
    if not math.isfinite(val):
        raise MotionError(f"line {line_no}", tok, "must be a finite number", src)
    return val


def read_at2(path: str | Path) -> GroundMotion:
    """A PEER AT2 acceleration record (values in g, converted to m/s^2 with ``G``).

    Four header lines (three free text, then ``NPTS=  4000, DT= .01000 SEC`` or the older
    ``4000 0.0100 NPTS, DT``), then the NPTS values in time order, any number per line.

    Raises:
        MotionError: empty file, missing or garbled NPTS/DT line, a token that is not a number,
            more or fewer values than NPTS (names the file and the line).
    """
    p = Path(path)
    src = str(p)
    lines = _read_lines(p)
    if len(lines) < 4:
        raise MotionError(f"line {len(lines) + 1}", "", "missing AT2 header: expected 3 text lines "
                          "and an NPTS/DT line", src)
    hdr = lines[3]
    m = _HDR_NGA.match(hdr) or _HDR_OLD.match(hdr)
    if m is None:
        raise MotionError("line 4", hdr.strip(), "must be the AT2 header 'NPTS= n, DT= dt SEC' or "
                          "'n dt NPTS, DT'", src)
    npts = int(m.group(1))
    dt = _number(m.group(2), 4, src)
    if npts < 2:
        raise MotionError("line 4", hdr.strip(), "NPTS must be >= 2", src)
    if not dt > 0:
        raise MotionError("line 4", hdr.strip(), "DT must be > 0", src)
    values: list[float] = []
    last = 4
    for i, line in enumerate(lines[4:], start=5):
        toks = line.split()
        if not toks:
            continue
        last = i
        for tok in toks:
            if len(values) == npts:
                raise MotionError(f"line {i}", tok, f"more values than NPTS = {npts} (line 4)", src)
            values.append(_number(tok, i, src))
    if len(values) < npts:
        raise MotionError(f"line {last}", len(values), f"file ends after {len(values)} values, "
                          f"fewer than NPTS = {npts} (line 4)", src)
    ag = np.asarray(values) * G
    _check_units(ag, "AT2 values", "g", src)
    return GroundMotion(ag, dt, p.stem, src)


def read_csv(path: str | Path) -> GroundMotion:
    """A CSV record: a header row, then time [s] in column 1 and acceleration in column 2.

    The acceleration is in m/s^2 unless its column name ends in ``_g`` (then g); a peak implausible
    for that unit is warned about (module doc). Lines starting with ``#`` and blank lines are
    skipped. The time must increase uniformly (:func:`ris_twin.motion.timebase.check_uniform`: every
    step the mean step to within one ULP of its printed digits, or 1e-3 of the step); the first time
    becomes ``t0``.

    Raises:
        MotionError: empty file, missing header, wrong number of columns, a value that is not a
            number, fewer than 2 rows, time not increasing or not uniform (names file and line; the
            worst line of a non-uniform time, its deviation and what to do).
    """
    p = Path(path)
    src = str(p)
    rows: list[tuple[int, list[str]]] = [
        (i, [c.strip() for c in line.split(",")])
        for i, line in enumerate(_read_lines(p), start=1)
        if line.strip() and not line.lstrip().startswith("#")
    ]
    if not rows:
        raise MotionError("line 1", "", "file has no header and no data", src)
    hdr_no, header = rows[0]
    if len(header) < 2 or any(not c for c in header):
        raise MotionError(f"line {hdr_no}", ",".join(header), "must be a header row with at least "
                          "two column names, e.g. 't,ag' or 't,ag_g'", src)
    if all(re.fullmatch(_NUM, c) for c in header):
        raise MotionError(f"line {hdr_no}", ",".join(header), "missing header row: expected column "
                          "names such as 't,ag' or 't,ag_g'", src)
    in_g = header[1].lower().endswith("_g")
    t_text: list[str] = []
    t_list: list[float] = []
    a_list: list[float] = []
    line_nos: list[int] = []
    for i, cells in rows[1:]:
        if len(cells) != len(header):
            raise MotionError(f"line {i}", ",".join(cells), f"must have {len(header)} columns like "
                              "the header", src)
        t_list.append(_number(cells[0], i, src))
        a_list.append(_number(cells[1], i, src))
        t_text.append(cells[0])
        line_nos.append(i)
    if len(t_list) < 2:
        raise MotionError(f"line {rows[-1][0]}", len(t_list), "need at least 2 data rows", src)
    t = np.asarray(t_list)
    tb = check_uniform(t, printed=printed_precision(t_text), src=src, row=lambda k: f"line {line_nos[k]}",
                       instead=_INSTEAD)
    ag = np.asarray(a_list) * (G if in_g else 1.0)
    _check_units(ag, header[1], "g" if in_g else "m/s^2", src)
    return GroundMotion(ag, tb.dt, p.stem, src, t0=tb.t0)


def load_record(path: str | Path) -> GroundMotion:
    """Read ``path`` with the reader chosen by its suffix (``.AT2``/``.at2`` or ``.csv``).

    Raises:
        MotionError: unknown suffix, missing file, or any reader error.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in (".at2", ".csv"):
        raise MotionError("file", str(p), "suffix must be .AT2 or .csv")
    if not p.is_file():
        raise MotionError("file", str(p), "does not exist")
    return read_at2(p) if suffix == ".at2" else read_csv(p)
