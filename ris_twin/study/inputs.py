"""Ground motions and directions for a sweep, from the ``--motion`` / ``--directions`` syntax.

``dir:FOLDER`` is every ``*.AT2``/``*.csv`` record in a folder (sorted by name); any other spec
(``verteq2``, ``file:PATH``, ``pulse:...``) goes to :func:`ris_twin.motion.load_motion`.
"""
from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from ris_twin.motion import GroundMotion, MotionError, components, load_motion, load_record, parse_direction
from ris_twin.study.errors import StudyError

__all__ = ["load_motions", "parse_directions", "table_components"]

log = logging.getLogger(__name__)
_SUFFIXES = (".at2", ".csv")


def load_motions(spec: str, option: str = "--motion") -> list[GroundMotion]:
    """The records named by ``spec`` (see the module docstring), names made unique.

    Raises:
        StudyError: unknown spec, missing file, empty folder, or an unreadable record (names ``option``).
    """
    s = spec.strip()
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
        raise StudyError(option, spec, f"cannot load the record (verteq2 | file:PATH | dir:FOLDER): {exc}") from None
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
