"""A recorded lab test read into the channel map's frame: (time or None, raw (n, C) in map order).

Inputs (``read_recording``):

* **MAT-files** v4/v5/v7 (``scipy.io.loadmat``) and v7.3 (HDF5, ``h5py``), holding what Simulink's
  "To Workspace" block or the model's logging saves:

  - *Structure With Time* (and *Structure*, its form without time): ``v.time`` and ``v.signals(i)``
    with ``.values`` (n x w), ``.label``, ``.blockName``. A width-1 signal is matched to a channel
    by its label (else the last part of its block name); one signal of width C (a Mux of the C
    inputs into one block) is taken by channel index.
  - *Array*: a plain n x C matrix (by index; with a ``tout``/``time``/``t`` vector beside it as its
    time), an n x (C + 1) matrix whose first column is time (a Scope's array), or one n x 1 vector per
    channel named like the channel.
  - a *timeseries converted to a struct* with ``Time`` and ``Data`` fields (``Data`` n x 1 named by
    the variable, or n x C by index). A timeseries object itself is a MATLAB class object (MCOS) that
    no reader outside MATLAB decodes: it is refused, naming the variable and what to save instead.
  - any other struct: its numeric fields by name, its ``time``/``t`` field as their time.

* **CSV/TSV** with a header row (delimiter sniffed): columns named like the map's channels, and an
  optional time column named ``time`` or ``t`` (seconds; ``time_s``, ``time [s]`` also read).

Channels are matched by the map's channel ``name`` (exactly, else ignoring case). Rows are 1-based,
as in MATLAB and a spreadsheet. Every refusal is one :class:`DaqError` naming the variable or column,
the row and the rule: a channel missing, unequal lengths, a non-finite value (the first bad row), a
time that does not increase or is not uniform.

**Uniform time, and its tolerance**: the one rule of :mod:`ris_twin.motion.timebase` (also used by
simulate, live and sweep for motion records): every step equals the mean step to within one unit in the
last printed place of the column (read from the CSV text: ``%.9g`` stamps below 10 s have 1e-8 s,
``%.6f`` stamps 1e-6 s; a MAT-file's doubles none) or 1e-3 of the step, whichever is larger, and every
stamp lies on the grid t0 + (row - 1)/rate to within the same. A column whose steps scatter more is
refused at its worst row with the deviation and what to do (resample, or leave the time out and give
``--rate``); one printed too coarsely to tell is refused likewise. The rate is 1/(mean step), set to
the nearest whole Hz when that is within the column's precision.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ris_twin.daq._matfile import Opaque, load_mat
from ris_twin.daq.errors import DaqError
from ris_twin.motion import Printed, check_uniform, stamp_tolerance

if TYPE_CHECKING:
    from collections.abc import Callable

    from numpy.typing import NDArray

    from ris_twin.daq.channel_map import ChannelMap

__all__ = ["MAT_SUFFIXES", "TEXT_SUFFIXES", "Recording", "check_time", "read_recording"]

MAT_SUFFIXES = (".mat",)
TEXT_SUFFIXES = (".csv", ".tsv", ".txt", ".dat")
_TIME_RE = re.compile(r"^(time|t|tout)(\s*[\[(]\s*s\s*[\])]|_s)?$", re.IGNORECASE)
_INSTEAD = "leave the time column out and give --rate"
# MCOS classes that hold signals: refused with the setting that saves a readable form
_SIGNAL_CLASSES = ("timeseries", "tscollection", "Simulink.SimulationData.Dataset", "Simulink.SimulationOutput",
                   "timetable", "table", "Simulink.Timeseries", "Simulink.TsArray", "object")


@dataclass(frozen=True, slots=True)
class Recording:
    """A recorded test in the map's frame.

    Attributes:
        path: the file. kind: its form (``MAT v5 'Structure With Time' variable 'daq'``, ``CSV (comma)``).
        raw: (n, C) raw channel values in map channel order (volts, or what the map's units say).
        t: (n,) the time column as read (s), checked finite, increasing and uniform; None without one.
        rate_hz: the rate of ``t`` (Hz), None without a time column.
        rate_rel_tol: the relative precision of ``rate_hz`` (what a ``--rate`` may differ by).
        origins: per channel, where it was found (``variable 'daq.signals(1).values' column 3``).
        time_origin: where the time came from, or None. ignored: variables/columns not used.
    """

    path: Path
    kind: str
    raw: NDArray[np.float64]
    t: NDArray[np.float64] | None
    rate_hz: float | None
    rate_rel_tol: float
    origins: tuple[str, ...]
    time_origin: str | None
    ignored: tuple[str, ...] = ()

    @property
    def n_samples(self) -> int:
        """n."""
        return int(self.raw.shape[0])


@dataclass(slots=True)
class _Time:
    where: str
    data: NDArray[np.float64]
    printed: Printed | None = None


@dataclass(slots=True)
class _Col:
    aliases: tuple[str, ...]
    where: str
    data: NDArray[np.float64]
    time: _Time | None


@dataclass(slots=True)
class _Found:
    """What a file offers: named columns, matrices (by index), class objects, the rest."""

    kind: str
    cols: list[_Col] = field(default_factory=list)
    mats: list[_Col] = field(default_factory=list)
    opaque: list[tuple[str, str]] = field(default_factory=list)
    ignored: list[str] = field(default_factory=list)
    row: Callable[[int], str] = lambda i: f"row {i + 1}"


def check_time(t: NDArray[np.float64], where: str, src: str, row: Callable[[int], str] | None = None,
               printed: Printed | None = None) -> tuple[float, float]:
    """Check a time column (:func:`ris_twin.motion.timebase.check_uniform`) and return (rate_hz, relative
    precision of the rate).

    Raises:
        DaqError: fewer than 2 stamps; a non-finite stamp; a stamp not after the one before; a step off the
            mean step, or a stamp off the grid, beyond the tolerance; too few digits to tell. Each names
            ``where`` and the row.
    """
    tb = check_uniform(t, printed=printed, where=where, src=src, row=row, error=DaqError, instead=_INSTEAD)
    return tb.rate_hz, tb.rate_rel_tol


def read_recording(path: str | Path, cmap: ChannelMap) -> Recording:
    """Read a recorded test and take the map's channels from it.

    Args:
        path: a MAT-file (``.mat``) or a CSV/TSV file with a header row.
        cmap: the channel map (its channel names, and its size C for the matrix forms).

    Raises:
        DaqError: as listed in the module doc, naming the variable or column and the row.
    """
    p = Path(path)
    src = str(p)
    if not p.is_file():
        raise DaqError("recording", src, "no such file" if not p.exists() else "is not a file")
    found = _from_mat(p) if p.suffix.lower() in MAT_SUFFIXES else _from_text(p)
    cols, times, how, used = _match(found, cmap, src)
    n = cols[0].data.shape[0]
    for c, ch in zip(cols, cmap.channels):
        if c.data.shape[0] != n:
            raise DaqError(c.where, f"{c.data.shape[0]} samples", f"channel {ch.name!r} must have as many samples as "
                           f"channel {cmap.channels[0].name!r} ({cols[0].where}: {n}): the channels are of unequal "
                           "lengths", src)
    raw = np.column_stack([c.data for c in cols]).astype(np.float64, copy=False)
    bad = ~np.isfinite(raw)
    if bad.any():
        i = int(np.flatnonzero(bad.any(axis=1))[0])
        j = int(np.flatnonzero(bad[i])[0])
        raise DaqError(f"{cols[j].where} {found.row(i)}", float(raw[i, j]), f"channel {cmap.channels[j].name!r}: "
                       "every sample must be finite (the first bad row)", src)
    t, rate, rel, t_where = None, None, 0.0, None
    if times:
        tm = times[0]
        for other in times[1:]:
            if other.data.shape != tm.data.shape or not np.allclose(other.data, tm.data, rtol=0,
                                                                    atol=stamp_tolerance(tm.data, tm.printed)):
                raise DaqError(other.where, f"{other.data.shape[0]} stamps", f"differs from {tm.where}: the channels "
                               "must share one time", src)
        if tm.data.shape[0] != n:
            raise DaqError(tm.where, f"{tm.data.shape[0]} stamps", f"must have one stamp per sample ({n}, as "
                           f"{cols[0].where}): unequal lengths", src)
        t, t_where = tm.data.astype(np.float64), tm.where
        rate, rel = check_time(t, t_where, src, found.row, tm.printed)
    elif n < 2:
        raise DaqError(cols[0].where, f"{n} sample(s)", "a recording needs at least 2 samples", src)
    ignored = [c.where for c in [*found.cols, *found.mats] if c.where not in used and c.where != t_where] + \
        found.ignored + [f"{w} ({k} object)" for w, k in found.opaque]
    return Recording(p, f"{found.kind}{how}", raw, t, rate, rel, tuple(c.where for c in cols), t_where,
                     tuple(ignored))


# --- matching -------------------------------------------------------------------------------------------

def _match(found: _Found, cmap: ChannelMap, src: str) -> tuple[list[_Col], list[_Time], str, set[str]]:
    """The column of each channel (map order), the distinct times they carry, how they matched, and the
    variables/columns used."""
    named: list[_Col | None] = []
    for ch in cmap.channels:
        hits = [c for c in found.cols if ch.name in c.aliases]
        if not hits:
            hits = [c for c in found.cols if ch.name.lower() in (a.lower() for a in c.aliases)]
        if len(hits) > 1:
            raise DaqError(f"channel {ch.name!r}", [h.where for h in hits], "is found more than once: rename or "
                           "remove all but one", src)
        named.append(hits[0] if hits else None)
    if all(c is not None for c in named):
        cols = [c for c in named if c is not None]
        return cols, _distinct_times(cols), ", channels by name", {c.where for c in cols}
    width = cmap.n_channels
    mats = [m for m in found.mats if m.data.shape[1] in (width, width + 1)]
    if len(mats) > 1:
        raise DaqError("recording", [m.where for m in mats], f"holds more than one n x {width} matrix: keep one, "
                       "or name the channels", src)
    if mats:
        m = mats[0]
        if m.data.shape[1] == width + 1:  # a Scope's array: [time, channels]
            tm = _Time(f"{m.where} column 1", m.data[:, 0])
            cols = [_Col((), f"{m.where} column {j + 2}", m.data[:, j + 1], tm) for j in range(width)]
            return cols, [tm], f", time and channels by index ({m.where} column 1, then 2-{width + 1})", {m.where}
        cols = [_Col((), f"{m.where} column {j + 1}", m.data[:, j], m.time) for j in range(width)]
        times = [m.time] if m.time is not None else []
        return cols, times, f", channels by index ({m.where} columns 1-{width})", {m.where}
    missing = [ch for ch, c in zip(cmap.channels, named) if c is None]
    names = {ch.name.lower() for ch in missing}
    blocking = sorted(found.opaque, key=lambda o: (o[0].rsplit(".", 1)[-1].lower() not in names,
                                                   o[1] not in _SIGNAL_CLASSES))
    if blocking and (blocking[0][1] in _SIGNAL_CLASSES or blocking[0][0].lower() in names):
        raise _opaque_error(*blocking[0], src)
    have = [f"{c.where} ({c.data.shape[0]})" for c in found.cols] + \
        [f"{m.where} ({m.data.shape[0]} x {m.data.shape[1]})" for m in found.mats] + \
        [f"{w} ({k} object)" for w, k in found.opaque]
    ch = missing[0]
    raise DaqError(f"channels[{ch.index}] {ch.name!r}", "missing", f"the recording has no variable, signal or column "
                   f"of that name (and no n x {width} matrix to take by index); found: "
                   f"{', '.join(have[:12]) or 'nothing numeric'}{' ...' if len(have) > 12 else ''}", src)


def _distinct_times(cols: list[_Col]) -> list[_Time]:
    out: list[_Time] = []
    for c in cols:
        if c.time is not None and all(c.time is not o for o in out):
            out.append(c.time)
    return out


def _opaque_error(where: str, cls: str, src: str) -> DaqError:
    var = where.split(".")[0].split("(")[0]
    if cls in ("Simulink.SimulationData.Dataset", "Simulink.SimulationOutput"):
        how = ("in Simulink set Configuration Parameters > Data Import/Export > Format to 'Structure with time' "
               "(or 'Array'), or save the numbers in Matlab: s = struct('Time', ts.Time, 'Data', ts.Data) for "
               f"each signal ts of {var}, then save('rec.mat', 's', '-v7')")
    else:
        how = ("set the To Workspace block's 'Save format' to 'Structure With Time' (or 'Array'), or convert it in "
               f"Matlab: {var} = struct('Time', {var}.Time, 'Data', {var}.Data); save('rec.mat', '{var}', '-v7')")
    return DaqError(f"variable {where!r}", f"MATLAB {cls} object", "is a MATLAB class (MCOS) object that only "
                    f"MATLAB can decode; {how}", src)


# --- MAT-files ------------------------------------------------------------------------------------------

def _is_time_name(name: str) -> bool:
    return bool(_TIME_RE.match(name.strip()))


def _vector(v: Any) -> NDArray[np.float64] | None:
    """A numeric n x 1 or 1 x n array (n >= 1) as (n,), else None."""
    if isinstance(v, np.ndarray) and v.dtype.kind in "fiub" and v.ndim == 2 and min(v.shape) == 1 and v.size >= 1:
        return np.asarray(v, dtype=np.float64).reshape(-1)
    return None


def _from_mat(p: Path) -> _Found:
    version, tree = load_mat(p)
    found = _Found(f"MAT v{version}")
    forms: list[str] = []
    top_time = None
    for k in ("time", "t", "tout"):
        vec = _vector(tree.get(k))
        if vec is not None and vec.size > 1:
            top_time = _Time(f"variable {k!r}", vec)
            break
    for name, value in tree.items():
        if top_time is not None and top_time.where == f"variable {name!r}":
            continue
        _walk(name, value, top_time, found, forms, (name,))
    if forms:
        found.kind += " " + ", ".join(sorted(set(forms)))
    return found


def _walk(path: str, v: Any, time: _Time | None, found: _Found, forms: list[str], aliases: tuple[str, ...]) -> None:
    if isinstance(v, Opaque):
        found.opaque.append((path, v.cls))
    elif isinstance(v, dict):
        _walk_struct(path, v, time, found, forms, aliases)
    elif isinstance(v, list):
        if v and all(isinstance(x, dict) for x in v):
            for i, x in enumerate(v):
                _walk(f"{path}({i + 1})", x, time, found, forms, (f"{path}({i + 1})",))
        else:
            found.ignored.append(f"{path} (cell)")
    elif isinstance(v, np.ndarray) and v.dtype.kind in "fiub" and v.size > 1:
        vec = _vector(v)
        if vec is not None:
            found.cols.append(_Col(aliases, f"variable {path!r}", vec, time))
        elif v.ndim == 2:
            found.mats.append(_Col(aliases, f"variable {path!r}", np.asarray(v, dtype=np.float64), time))
        else:
            found.ignored.append(f"{path} ({' x '.join(map(str, v.shape))})")


def _walk_struct(path: str, v: dict[str, Any], time: _Time | None, found: _Found, forms: list[str],
                 aliases: tuple[str, ...]) -> None:
    keys = {k.lower(): k for k in v}
    if "signals" in v and "time" in v:  # Simulink 'Structure With Time' / 'Structure'
        tv = _vector(v["time"])
        tm = _Time(f"variable '{path}.time'", tv) if tv is not None and tv.size > 1 else None
        forms.append(f"'Structure With Time' variable {path!r}" if tm else f"'Structure' variable {path!r}")
        sigs = v["signals"] if isinstance(v["signals"], list) else [v["signals"]]
        for i, s in enumerate(sigs, start=1):
            if not isinstance(s, dict) or "values" not in s:
                found.ignored.append(f"{path}.signals({i})")
                continue
            label, block = (str(s[k]) if isinstance(s.get(k), str) else "" for k in ("label", "blockName"))
            names = tuple(n for n in (label.strip(), block.rsplit("/", 1)[-1].strip()) if n)
            _walk(f"{path}.signals({i}).values", s["values"], tm or time, found, forms, names)
        return
    if "time" in keys and "data" in keys:  # a timeseries converted to a struct
        tv = _vector(v[keys["time"]])
        tm = _Time(f"variable '{path}.{keys['time']}'", tv) if tv is not None else time
        forms.append(f"timeseries struct {path!r}")
        nm = v.get(keys.get("name", ""), "")
        names = tuple(n for n in (*aliases, nm.strip() if isinstance(nm, str) else "") if n)
        _walk(f"{path}.{keys['data']}", v[keys["data"]], tm, found, forms, names)
        return
    tf = next((k for k in v if _is_time_name(k) and _vector(v[k]) is not None), None)
    tm = _Time(f"variable '{path}.{tf}'", _vector(v[tf])) if tf else time  # type: ignore[arg-type]
    for k, x in v.items():
        if k != tf:
            _walk(f"{path}.{k}", x, tm, found, forms, (k, f"{path}.{k}"))


# --- CSV/TSV --------------------------------------------------------------------------------------------

def _from_text(p: Path) -> _Found:
    from ris_twin.daq._delimited import load_delimited

    d = load_delimited(p)
    found = _Found(f"{'TSV' if d.delimiter == chr(9) else 'CSV'} ({d.delimiter_name}-delimited)", row=d.row)
    tcols = [j for j, n in enumerate(d.names) if _is_time_name(n)]
    if len(tcols) > 1:
        raise DaqError("recording", [d.names[j] for j in tcols], "has more than one time column: keep one", str(p))
    tm = _Time(f"column {d.names[tcols[0]]!r}", d.data[:, tcols[0]], d.printed(tcols[0])) if tcols else None
    for j, n in enumerate(d.names):
        if j not in tcols:
            found.cols.append(_Col((n,), f"column {n!r}", d.data[:, j], tm))
    return found
