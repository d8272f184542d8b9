"""Ground motions and directions for a sweep, from the ``--motion`` / ``--directions`` syntax.

``verteq2`` is the shipped VERTEQ-II-like record (``ris_twin.motion``); when its data file is not
installed the generator is run once per process instead (same record, ~7 s). ``file:PATH`` is one
PEER AT2 or CSV record, ``dir:FOLDER`` every ``*.AT2``/``*.csv`` in a folder (sorted by name); any
other spec goes to ``ris_twin.motion.load_motion`` when that exists (e.g. ``pulse:...``).
"""
from __future__ import annotations

import functools
import logging
from pathlib import Path

import numpy as np

from ris_twin import motion as _motion_pkg
from ris_twin.motion.direction import components, parse_direction
from ris_twin.motion.errors import MotionError
from ris_twin.motion.ground_motion import GroundMotion
from ris_twin.motion.records import load_record
from ris_twin.study.errors import StudyError

__all__ = ["load_motions", "parse_directions", "table_components"]

log = logging.getLogger(__name__)
_SUFFIXES = (".at2", ".csv")


@functools.lru_cache(maxsize=1)
def _verteq2() -> GroundMotion:
    from ris_twin.motion import synthetic

    try:
        return synthetic.verteq2()
    except MotionError:
        log.info("verteq2 data file missing: generating the VERTEQ-II-like record")
        m = synthetic.make_verteq2_like()
        return GroundMotion(m.ag, m.dt, "verteq2_like", m.source, m.t0)


def load_motions(spec: str, option: str = "--motion") -> list[GroundMotion]:
    """The records named by ``spec`` (see the module docstring), names made unique.

    Raises:
        StudyError: unknown spec, missing file, empty folder, or an unreadable record (names ``option``).
    """
    s = spec.strip()
    try:
        if s == "verteq2":
            out = [_verteq2()]
        elif s.startswith("file:"):
            out = [load_record(s[5:])]
        elif s.startswith("dir:"):
            folder = Path(s[4:])
            if not folder.is_dir():
                raise StudyError(option, spec, "dir:FOLDER must name an existing folder")
            files = sorted(p for p in folder.iterdir() if p.suffix.lower() in _SUFFIXES)
            if not files:
                raise StudyError(option, spec, "dir:FOLDER holds no *.AT2 or *.csv record")
            out = [load_record(p) for p in files]
        elif hasattr(_motion_pkg, "load_motion"):
            out = [_motion_pkg.load_motion(s)]
        else:
            raise StudyError(option, spec, "must be verteq2, file:PATH or dir:FOLDER")
    except MotionError as exc:
        raise StudyError(option, spec, f"cannot load the record: {exc}") from None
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
