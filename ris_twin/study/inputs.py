"""Ground motions and directions for a sweep, from the ``--motion`` / ``--directions`` syntax.

``dir:FOLDER`` is every ``*.AT2``/``*.csv`` record in a folder (sorted by name);
``set:NAME[:key=value,...]`` a record set (:data:`ris_twin.motion.RECORD_SETS`, e.g.
``set:fema-p695-far-field``), one motion per horizontal component, with the keys ``components`` (``a``,
``b`` or ``ab``, default ``ab``) and ``normalise`` (``fema-p695``: FEMA P695 eq A-1, or ``none``, the
default), e.g. ``set:fema-p695-far-field:components=a,normalise=fema-p695``; any other spec
(``verteq2``, ``file:PATH``, ``pulse:...``) goes to :func:`ris_twin.motion.load_motion`. Each motion,
a set's components too, is applied along each of the sweep's ``--directions``.
"""
from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from ris_twin.motion import (
    RECORD_SETS,
    GroundMotion,
    MotionError,
    components,
    load_motion,
    load_record,
    load_record_set,
    parse_direction,
)
from ris_twin.study.errors import StudyError

__all__ = ["load_motions", "parse_directions", "table_components"]

log = logging.getLogger(__name__)
_SUFFIXES = (".at2", ".csv")
_SET_KEYS = {"components": ("a", "b", "ab"), "normalise": ("fema-p695", "none")}


def _load_set(spec: str, body: str, option: str) -> list[GroundMotion]:
    """The motions of ``set:NAME[:key=value,...]`` (``body`` is what follows ``set:``)."""
    name, _, opts = (t.strip() for t in body.partition(":"))
    if name not in RECORD_SETS:
        raise StudyError(option, spec, f"unknown record set {name!r}; use set:NAME with NAME one of "
                         f"{', '.join(RECORD_SETS)}")
    args: dict[str, str] = {}
    for item in (t.strip() for t in opts.split(",") if t.strip()):
        key, sep, val = (t.strip() for t in item.partition("="))
        if not sep or key not in _SET_KEYS:
            raise StudyError(option, spec, f"unknown record-set setting {item!r}; use key=value with keys "
                             f"{', '.join(_SET_KEYS)}")
        if val not in _SET_KEYS[key]:
            raise StudyError(option, spec, f"record-set setting {key}={val!r} must be one of "
                             f"{', '.join(_SET_KEYS[key])}")
        if key in args:
            raise StudyError(option, spec, f"record-set setting {key!r} given twice")
        args[key] = val
    norm = args.get("normalise", "none")
    try:
        return load_record_set(name, components=args.get("components", "ab"),
                               normalise=None if norm == "none" else norm)
    except MotionError as exc:
        raise StudyError(option, spec, f"cannot load the record set: {exc}") from None


def load_motions(spec: str, option: str = "--motion") -> list[GroundMotion]:
    """The records named by ``spec`` (see the module docstring), names made unique.

    Raises:
        StudyError: unknown spec, missing file, empty folder, an unreadable record, an unknown record
            set or setting, or a record set's package not installed (names ``option``).
    """
    s = spec.strip()
    if s.startswith("set:"):
        return _load_set(spec, s[4:], option)
    try:
        if s.startswith("dir:"):
            folder = Path(s[4:])
            if not folder.is_dir():
                raise StudyError(option, spec, "dir:FOLDER must name an existing folder")
            files = sorted(p for p in folder.iterdir() if p.suffix.lower() in _SUFFIXES)
            if not files:
                raise StudyError(option, spec, "dir:FOLDER holds no *.AT2 or *.csv record")
            out = [load_record(p) for p in files]
        else:
            out = [load_motion(s)]
    except MotionError as exc:
        raise StudyError(option, spec, f"cannot load the record (verteq2 | file:PATH | dir:FOLDER | set:NAME): {exc}") from None
    seen: dict[str, int] = {}
    named = []
    for m in out:
        k = seen.get(m.name, 0)
        seen[m.name] = k + 1
        named.append(m if k == 0 else GroundMotion(m.ag, m.dt, f"{m.name}_{k + 1}", m.source, m.t0))
    return named


def parse_directions(text: str, option: str = "--directions") -> list[float]:
    """Directions in degrees from ``front-to-back,side-to-side`` or numbers (``0,90``).

    Raises:
        StudyError: an unknown name or a non-number (names ``option``).
    """
    out: list[float] = []
    for tok in text.split(","):
        try:
            out.append(parse_direction(tok, option))
        except MotionError as exc:
            raise StudyError(option, text, f"{tok.strip()!r}: {exc.rule}") from None
    return sorted(set(out))


def table_components(ag: np.ndarray, scale: float, direction_deg: float) -> np.ndarray:
    """The (n, 2) table-axis record of ``ag`` (m/s^2) scaled to ``scale`` % along the direction."""
    return components(np.asarray(ag, dtype=np.float64) * (scale / 100.0), direction_deg)
