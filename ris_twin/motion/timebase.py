"""Whether a time column is a uniform grid: the one rule of every record reader (motion CSV, lab recordings).

**The rule.** A column of n stamps is uniform when every step equals the mean step
``dt = (t_last - t_0)/(n - 1)`` to within ``tol = max(u (1 + 1/(n - 1)) + 8 eps max|t|, 1e-3 dt)`` and every
stamp lies within ``max(u + 8 eps max|t|, 1e-3 dt)`` of the grid ``t_0 + i dt``, where u is one unit in the
last place (ULP) of the digits the column is printed with.

*Why u.* A stamp printed to its last digit is off the true time by at most half a ULP, u/2; a step (the
difference of two stamps) by at most u, and the mean step by u/(n - 1). So on a uniform grid the steps
differ from the mean step by at most u (1 + 1/(n - 1)), and the stamps from the fitted grid by u; the
parsed doubles add a few eps max|t|. A 4096-Hz record written with numpy's ``%.9g`` (9 significant
digits, what Matlab, Excel and most DAQ exports write) has u = 1e-8 s below 10 s: its steps scatter by
4e-5 of dt, which the old fixed 1e-6 relative tolerance refused. u is read from the text
(:func:`printed_precision`): the coarser of the column's fixed decimals (``%.6f``: u = 1e-6 s) and its
significant digits at the largest stamp (``%.9g``: u = 10^(floor(log10 max|t|) - 8)); a binary column
(MAT-file) has u = 0.

*Why the 1e-3 floor.* A stamp 1e-3 dt off its grid point moves the sample by 0.24 us at 4096 Hz: for
ground motion up to 50 Hz that changes the acceleration by less than 2 pi 50 Hz x 1e-3 dt = 8e-5 of its
amplitude, far below the accelerometers' noise, and binary time vectors (single precision, or a
Simulink clock accumulated step by step) scatter that much without any sample missing. Above the floor
and the printing, the column is not a grid: a lost or doubled sample (a step of 2 dt or 0), a clock
that jumps, two files pasted together; refusing it beats integrating on a wrong time. Real jitter of
1 % of a step is ten times the floor.

*Too few digits.* When the steps scatter by more than the floor but within the printing, and u itself
is a tenth of the step or more (``%.6g`` stamps above 100 s at 1 kHz), the digits cannot tell a
uniform grid from 10 % jitter: the column is refused with "print more digits, or give the step". A
column of short exact decimals (``0, 0.01, 0.02``) has steps equal to round-off and passes.

The refusals name the worst row, its deviation (s and % of dt) and what to do (resample, or give the step
in the caller's words). The rate ``1/dt`` is set to the nearest whole Hz when that is
within the column's precision.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ris_twin.motion.errors import MotionError

if TYPE_CHECKING:
    from collections.abc import Callable, Iterable

    from numpy.typing import NDArray

    from ris_twin.errors import RisTwinError

__all__ = ["COARSE", "RTOL", "Printed", "Timebase", "check_uniform", "printed_precision", "stamp_tolerance"]

RTOL = 1e-3
"""Relative floor of the step tolerance (of dt): sample-time errors below it do not matter (module doc)."""
COARSE = 0.1
"""A ULP of this fraction of the step or more cannot resolve the step."""
_EPS = float(np.finfo(np.float64).eps)
_TOKEN = re.compile(r"^\s*[-+]?(\d*)(?:\.(\d*))?(?:[eEdD]([-+]?\d+))?\s*$")
_INSTEAD = "leave the time out and give the step"


@dataclass(frozen=True, slots=True)
class Printed:
    """How a column of decimal text is printed: the most decimals and the most significant digits of its
    values (None: not text, e.g. a MAT-file's doubles)."""

    decimals: int | None = None
    digits: int | None = None

    def ulp(self, big: float) -> float:
        """One unit in the last printed place for values up to ``big`` (s): the coarser of the fixed-decimals
        and the significant-digits reading; 0 for binary."""
        if self.decimals is None or self.digits is None or not big > 0 or not math.isfinite(big):
            return 0.0
        fixed = 10.0 ** -self.decimals
        sig = 10.0 ** (math.floor(math.log10(big)) - self.digits + 1) if self.digits > 0 else fixed
        return max(fixed, sig)

    def describe(self) -> str:
        """``9 significant digits`` / ``6 decimals`` / ``binary``."""
        if self.decimals is None or self.digits is None:
            return "binary stamps"
        return f"{self.digits} significant digits, {self.decimals} decimals"


def printed_precision(tokens: Iterable[str]) -> Printed:
    """The :class:`Printed` of decimal text tokens (``0.100097656``, ``1.5e-3``); tokens that are not plain
    decimals are skipped."""
    decimals = digits = 0
    seen = False
    for tok in tokens:
        m = _TOKEN.match(tok)
        if m is None:
            continue
        whole, frac, exp = m.group(1), m.group(2) or "", int(m.group(3) or 0)
        mant = (whole + frac).lstrip("0")
        seen = True
        decimals = max(decimals, len(frac) - exp)
        digits = max(digits, len(mant))
    return Printed(decimals, digits) if seen else Printed()


def _big(t: NDArray[np.float64]) -> float:
    return float(np.max(np.abs(t))) if t.size else 0.0


def stamp_tolerance(t: NDArray[np.float64], printed: Printed | None = None) -> float:
    """How far a stamp may lie off the uniform grid (s): max(u + 8 eps max|t|, 1e-3 dt) (module doc)."""
    big = _big(t)
    if big == 0.0 or not math.isfinite(big):
        return 0.0
    dt = abs(float(t[-1] - t[0])) / (t.size - 1) if t.size > 1 else 0.0
    return max((printed or Printed()).ulp(big) + 8.0 * _EPS * big, RTOL * dt)


@dataclass(frozen=True, slots=True)
class Timebase:
    """A uniform time column.

    Attributes:
        t0: the first stamp (s). dt: the step (s): the mean step, or 1/(whole Hz) within the precision.
        n: stamps. ulp: one unit in the last printed place (s; 0 for binary).
        step_tol: how far a step may differ from ``dt`` (s). rate_rel_tol: the relative precision of 1/dt.
        worst_step: the largest |step - mean step| found (s).
    """

    t0: float
    dt: float
    n: int
    ulp: float
    step_tol: float
    rate_rel_tol: float
    worst_step: float

    @property
    def rate_hz(self) -> float:
        """1/dt (Hz)."""
        return 1.0 / self.dt


def check_uniform(t: NDArray[np.float64], *, printed: Printed | None = None, where: str = "",
                  src: str | None = None, row: Callable[[int], str] | None = None,
                  error: type[RisTwinError] = MotionError, instead: str = _INSTEAD) -> Timebase:
    """Check a time column against the rule of the module doc.

    Args:
        t: (n,) stamps (s). printed: how the column is printed (None: binary).
        where: the column's name in messages (``column 'time'``; "" for none). src: the file.
        row: names the 0-based row ``i`` (default ``row i+1``). error: the error class to raise.
        instead: how to give the step without the time column, in the caller's words (the refusals say
            "resample the record onto a uniform step, or {instead}").

    Raises:
        RisTwinError: (``error``) fewer than 2 stamps, a non-finite stamp, a stamp not after the one
            before, a step off the mean step or a stamp off the grid beyond the tolerance (the worst row,
            its deviation, what to do), digits too coarse to tell; each names ``where``, the row and ``src``.
    """
    name = row or (lambda i: f"row {i + 1}")
    pr = printed or Printed()
    hint = f"resample the record onto a uniform step, or {instead}"

    def field(i: int | None = None) -> str:
        return " ".join(s for s in (where, "" if i is None else name(i)) if s) or "time"

    t = np.asarray(t, dtype=np.float64)
    n = int(t.shape[0])
    if n < 2:
        raise error(field(), f"{n} sample(s)", "a recording needs at least 2 samples", src)
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        raise error(field(int(bad[0])), float(t[bad[0]]), "every time stamp must be finite", src)
    big = _big(t)
    u = pr.ulp(big)
    span = float(t[-1] - t[0])
    mean = span / (n - 1)
    coarse = (f"the time is printed too coarsely to resolve the step {mean:.6g} s (stamps up to {big:.6g} s "
              f"at {pr.describe()}: 1 ULP = {u:.2g} s); print it with more digits, or {instead}")
    round_off = 8.0 * _EPS * big
    print_tol = u * (1.0 + 1.0 / (n - 1)) + round_off
    step_tol = max(print_tol, RTOL * mean)
    steps = np.diff(t)
    back = np.flatnonzero(steps <= 0)
    if back.size:
        i = int(back[0]) + 1
        again = (f" (a repeated stamp: is the time printed with too few digits? Print more, or {instead})"
                 if t[i] == t[i - 1] else "")
        raise error(field(i), float(t[i]), f"time must increase: {name(i - 1)} is {float(t[i - 1])!r}{again}", src)
    dev = steps - mean
    k = int(np.argmax(np.abs(dev)))
    worst = float(abs(dev[k]))
    basis = f"1 ULP of the printed time ({pr.describe()})" if print_tol > RTOL * mean else f"{RTOL:g} of the step"
    if RTOL * mean < worst <= step_tol and u >= COARSE * mean:  # rounding could explain it, or hide jitter
        raise error(field(), f"step {mean:.6g} s", coarse, src)
    if worst > step_tol:
        i = k + 1
        raise error(field(i), float(t[i]), f"time is not uniform: the step from {name(i - 1)} is {steps[k]:.9g} s, "
                    f"{dev[k]:+.3g} s ({100 * dev[k] / mean:+.3g} %) off the mean step {mean:.9g} s (the worst step; "
                    f"tolerance {step_tol:.2g} s = {basis}); {hint}", src)
    grid_fit = np.abs(t - (t[0] + np.arange(n) * mean))
    rel = max(2.0 * (u + round_off), 2.0 * float(grid_fit.max())) / span
    rate = 1.0 / mean
    whole = float(round(rate))
    dt = 1.0 / whole if whole > 0 and abs(whole - rate) <= rel * rate else mean
    grid_tol = max(u + round_off, RTOL * mean)
    off = np.abs(t - (t[0] + np.arange(n) * dt))
    j = int(np.argmax(off))
    if off[j] > grid_tol:
        raise error(field(j), float(t[j]), f"time is not uniform: {t[j] - t[0] - j * dt:+.3g} s off the grid t0 + "
                    f"(row - 1)/{1.0 / dt:.9g} Hz that fits the column (the worst stamp; tolerance {grid_tol:.2g} s): "
                    f"the clock drifts; {hint}", src)
    return Timebase(float(t[0]), dt, n, u, step_tol, max(rel, 4.0 * _EPS), worst)
