"""The trial grid of an incremental dynamic analysis (thesis Ch. 5.5.3) and its option syntax.

The thesis' study: VERTEQ-II scaled "from 0 to 100 % at increments of 5 %", N = 1, 2, 4, 8, the
eccentricity e_y = 0, 12, 24, 36 cm and two directions, "640 trials". 0..100 % in 5 % steps are 21
scales (672 trials); 640 = 20 x 4 x 4 x 2 is reproduced only by 20 scales, i.e. 5..100 % (the 0 %
trial is trivially at rest and was evidently not counted or not run). The default grid is therefore
``5:100:5``: 640 trials.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from ris_twin.study.errors import StudyError

__all__ = ["Trial", "DEFAULT_SCALES", "DEFAULT_CABINETS", "DEFAULT_ECC", "DEFAULT_DIRECTIONS", "SWEEP_DT",
           "parse_scales", "parse_cabinets", "parse_ecc", "build_trials"]

DEFAULT_SCALES = "5:100:5"
DEFAULT_CABINETS = "1,2,4,8"
DEFAULT_ECC = "0,0.12,0.24,0.36"
DEFAULT_DIRECTIONS = "front-to-back,side-to-side"
SWEEP_DT = 2e-3
"""Default sweep step (s). bench/bench_study.py checks it against 1 ms on the 640-trial study:
pre-impact peaks agree to 2e-4 (d_max), 9e-4 (a_max), 1.8e-3 (theta_max) relative, and the
impact/accel/ok status of all 640 trials is identical; it halves the study's wall time."""


@dataclass(frozen=True, slots=True)
class Trial:
    """One trial of the sweep (eccentricity along Y_t as the thesis: e = (0, ecc_m)).

    Attributes:
        motion: the record's name.
        scale: ground-motion scale (%).
        n_cabinets: N.
        ecc_m: e_y (m).
        direction_deg: loading direction (deg, 0 = front-to-back = Y_t).
        dt: integration step (s).
        after_impact_s: the trial stops this long after its first impact (None: the whole record).
            Post-impact peaks are not valid anyway (thesis Ch. 5.5.1); the status and the impact
            fields do not depend on it (``model.lanes``).
    """

    motion: str
    scale: float
    n_cabinets: int
    ecc_m: float
    direction_deg: float
    dt: float
    after_impact_s: float | None = None

    @property
    def trial_id(self) -> str:
        """A stable text key: the same trial always has the same id (resume key).

        Numbers are written ``%g`` (the grid's ids since the first sweep), or in round-trip form
        where ``%g`` would lose digits (a bisected scale such as 123.390625 %), so two different
        trials never share an id. A trial that stops after its impact says so (``|stop=1``): its
        post-impact peaks differ from the whole record's, so it is a different result.
        """
        tid = (f"{self.motion}|s={_key(self.scale)}|N={self.n_cabinets}|e={_key(self.ecc_m)}"
               f"|d={_key(self.direction_deg)}|dt={_key(self.dt)}")
        return tid if self.after_impact_s is None else f"{tid}|stop={_key(self.after_impact_s)}"

    @property
    def config(self) -> tuple[str, int, float, float]:
        """The configuration this trial belongs to (all scales of it form one Dask task)."""
        return (self.motion, self.n_cabinets, self.ecc_m, self.direction_deg)


def _key(x: float) -> str:
    """``%g`` of ``x``, or its round-trip ``repr`` when ``%g`` would not read back as ``x``."""
    g = f"{x:g}"
    return g if float(g) == x else repr(float(x))


def _number(tok: str, option: str, text: str) -> float:
    try:
        x = float(tok)
    except ValueError:
        x = math.nan
    if not math.isfinite(x):
        raise StudyError(option, text, f"{tok!r} is not a finite number") from None
    return x


def parse_scales(text: str, option: str = "--scales") -> list[float]:
    """Scales in % from ``START:STOP:STEP`` (STOP included) or ``a,b,c``.

    Raises:
        StudyError: bad syntax, negative scale, zero/negative step, or an empty list.
    """
    t = text.strip()
    if not t:
        raise StudyError(option, text, "must be START:STOP:STEP or a comma list such as 25,50,100")
    if ":" in t:
        parts = t.split(":")
        if len(parts) != 3:
            raise StudyError(option, text, "range syntax is START:STOP:STEP, e.g. 0:100:5")
        a, b, h = (_number(p, option, text) for p in parts)
        if h <= 0 or b < a:
            raise StudyError(option, text, "needs STEP > 0 and STOP >= START")
        n = int(math.floor((b - a) / h + 1e-9)) + 1
        vals = [round(a + k * h, 10) for k in range(n)]
    else:
        vals = [_number(p, option, text) for p in t.split(",") if p.strip()]
    if not vals or any(v < 0 for v in vals):
        raise StudyError(option, text, "scales must be >= 0 % and at least one is needed")
    return sorted(set(vals))


def parse_cabinets(text: str, option: str = "--cabinets") -> list[int]:
    """Numbers of cabinets ``1,2,4,8`` (each an integer in [1, 16])."""
    out: list[int] = []
    for tok in text.split(","):
        x = _number(tok.strip(), option, text) if tok.strip() else math.nan
        if not (math.isfinite(x) and x.is_integer() and 1 <= x <= 16):
            raise StudyError(option, text, "must be a comma list of integers in [1, 16]")
        out.append(int(x))
    return sorted(set(out))


def parse_ecc(text: str, option: str = "--ecc") -> list[float]:
    """Eccentricities e_y in m, ``0,0.12,0.24,0.36`` (each |e| <= 0.5 m = l_y / 2)."""
    out: list[float] = []
    for tok in text.split(","):
        if not tok.strip():
            raise StudyError(option, text, "must be a comma list of eccentricities in m")
        x = _number(tok.strip(), option, text)
        if abs(x) > 0.5:
            raise StudyError(option, text, f"{x:g} m is outside [-0.5, 0.5] m (l_y / 2)")
        out.append(x)
    return sorted(set(out))


def build_trials(motions: Sequence[str], scales: Sequence[float], cabinets: Sequence[int],
                 eccs: Sequence[float], directions: Sequence[float], dt: float,
                 after_impact_s: float | None = None) -> list[Trial]:
    """The full factorial grid, ordered config by config (motion, N, ecc, direction, then scale)."""
    return [Trial(m, float(s), int(n), float(e), float(d), float(dt), after_impact_s)
            for m in motions for n in cabinets for e in eccs for d in directions for s in scales]
