"""Response spectra (pyrotd) and the GR-63-CORE Zone 4 required response spectrum (RRS)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ris_twin.motion.errors import MotionError
from ris_twin.motion.ground_motion import G, GroundMotion

__all__ = ["RRS_PATH", "RequiredSpectrum", "RrsCheck", "check_rrs", "load_rrs", "response_spectrum"]

RRS_PATH = Path(__file__).resolve().parent.parent / "data" / "gr63_zone4_rrs.csv"
"""The shipped copy of ``shared/data/gr63_zone4_rrs.csv`` (GR-63 Zone 4, 2 % damping)."""

_RING_TIME_CONSTANTS = 3.0
_MAX_PAD = 120.0


def _freqs(freqs_hz: NDArray[np.float64]) -> NDArray[np.float64]:
    f = np.asarray(freqs_hz, dtype=np.float64)
    if f.ndim != 1 or f.size == 0 or not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise MotionError("freqs_hz", f.shape if f.ndim != 1 else "values",
                          "must be a non-empty 1-D array of finite frequencies > 0 Hz")
    return f


def psa_g(ag_g: NDArray[np.float64], dt: float, freqs_hz: NDArray[np.float64],
          damping: float) -> NDArray[np.float64]:
    """Pseudo-spectral acceleration [g] of ``ag_g`` [g] sampled at ``dt`` (no validation).

    pyrotd works in the frequency domain, i.e. on a periodic record: without padding, the
    oscillator's free vibration after the record end wraps round onto the start. The record is
    therefore zero-padded by three decay time constants ``1 / (2 pi zeta f)`` (at most 120 s). To
    keep the high frequencies cheap, the oscillators are taken in octave groups, each padded for
    the lowest frequency of its group.
    """
    out = np.empty(freqs_hz.size)
    octave = np.floor(np.log2(freqs_hz / float(np.min(freqs_hz)))).astype(int)
    for k in np.unique(octave):
        sel = octave == k
        f = freqs_hz[sel]
        pad = min(_RING_TIME_CONSTANTS / (2 * math.pi * damping * float(np.min(f))), _MAX_PAD)
        n = ag_g.size + int(math.ceil(pad / dt))
        import pyrotd  # imported here: pyrotd + scipy.fft add 0.3 s to every start-up
        from scipy.fft import next_fast_len

        x = np.zeros(next_fast_len(n, real=True))
        x[: ag_g.size] = ag_g
        resp = pyrotd.calc_spec_accels(dt, x, f, damping)
        out[sel] = np.asarray(resp.spec_accel, dtype=np.float64)
    return out


def response_spectrum(motion: GroundMotion, freqs_hz: NDArray[np.float64],
                      damping: float = 0.02) -> NDArray[np.float64]:
    """Pseudo-spectral acceleration of ``motion`` at ``freqs_hz``, shape like freqs_hz, in g.

    Args:
        motion: the ground motion.
        freqs_hz: oscillator frequencies [Hz], shape (m,), > 0.
        damping: oscillator damping ratio, in (0, 1).

    References:
        pyrotd (A. Kottke), ``calc_spec_accels``: frequency-domain SDOF response.

    Raises:
        MotionError: bad ``freqs_hz`` or ``damping``.
    """
    f = _freqs(freqs_hz)
    if not (0 < damping < 1):
        raise MotionError("damping", damping, "must be in (0, 1)")
    return psa_g(np.asarray(motion.ag) / G, motion.dt, f, damping)


@dataclass(frozen=True, slots=True)
class RequiredSpectrum:
    """A required response spectrum given by breakpoints, interpolated log-log.

    Args:
        freqs_hz: breakpoint frequencies [Hz], shape (k,), increasing.
        accel_g: spectral acceleration at the breakpoints [g], shape (k,), > 0.
        source: file it came from.
    """

    freqs_hz: NDArray[np.float64] = field(repr=False)
    accel_g: NDArray[np.float64] = field(repr=False)
    source: str

    def __post_init__(self) -> None:
        f = np.array(self.freqs_hz, dtype=np.float64)
        a = np.array(self.accel_g, dtype=np.float64)
        if f.ndim != 1 or f.size < 2 or f.shape != a.shape:
            raise MotionError("RequiredSpectrum.freqs_hz", f.shape, "must be 1-D with >= 2 "
                              "breakpoints, the same shape as accel_g", self.source)
        if np.any(f <= 0) or np.any(np.diff(f) <= 0):
            raise MotionError("RequiredSpectrum.freqs_hz", f.tolist(), "must be > 0 and increasing",
                              self.source)
        if np.any(a <= 0) or not np.all(np.isfinite(a)):
            raise MotionError("RequiredSpectrum.accel_g", a.tolist(), "must be finite and > 0",
                              self.source)
        f.flags.writeable = False
        a.flags.writeable = False
        object.__setattr__(self, "freqs_hz", f)
        object.__setattr__(self, "accel_g", a)

    def at(self, freqs_hz: NDArray[np.float64] | float) -> NDArray[np.float64]:
        """The RRS [g] at ``freqs_hz`` (log-log interpolation), same shape.

        Raises:
            MotionError: a frequency outside the breakpoint range.
        """
        f = np.asarray(freqs_hz, dtype=np.float64)
        lo, hi = self.freqs_hz[0], self.freqs_hz[-1]
        if np.any(f < lo * (1 - 1e-12)) or np.any(f > hi * (1 + 1e-12)) or np.any(np.isnan(f)):
            raise MotionError("RequiredSpectrum.at.freqs_hz", [float(f.min()), float(f.max())],
                              f"must lie in [{lo:g}, {hi:g}] Hz", self.source)
        lf = np.clip(np.log(f), math.log(lo), math.log(hi))
        return np.exp(np.interp(lf, np.log(self.freqs_hz), np.log(self.accel_g)))


def load_rrs(path: str | Path | None = None) -> RequiredSpectrum:
    """The RRS from a CSV of ``frequency_hz,acceleration_g`` rows (``#`` lines are comments).

    Args:
        path: the file; ``None`` reads the shipped GR-63 Zone 4 table ``RRS_PATH``.

    Raises:
        MotionError: missing file, header or a non-numeric value (names the file and line).
    """
    p = RRS_PATH if path is None else Path(path)
    src = str(p)
    try:
        lines = p.read_text(encoding="utf-8").splitlines()
    except OSError as exc:
        raise MotionError("file", src, f"cannot be read: {exc.strerror}") from None
    rows = [(i, ln) for i, ln in enumerate(lines, start=1)
            if ln.strip() and not ln.lstrip().startswith("#")]
    if not rows or [c.strip() for c in rows[0][1].split(",")] != ["frequency_hz", "acceleration_g"]:
        first = rows[0] if rows else (len(lines) + 1, "")
        raise MotionError(f"line {first[0]}", first[1], "must be the header "
                          "'frequency_hz,acceleration_g'", src)
    freqs: list[float] = []
    accs: list[float] = []
    for i, ln in rows[1:]:
        cells = [c.strip() for c in ln.split(",")]
        try:
            if len(cells) != 2:
                raise ValueError
            freqs.append(float(cells[0]))
            accs.append(float(cells[1]))
        except ValueError:
            raise MotionError(f"line {i}", ln, "must be two numbers 'frequency_hz,acceleration_g'",
                              src) from None
    return RequiredSpectrum(np.asarray(freqs), np.asarray(accs), src)


@dataclass(frozen=True, slots=True)
class RrsCheck:
    """How a test response spectrum (TRS) compares with an RRS (GR-63: TRS >= RRS over 1-50 Hz,
    TRS <= 1.3 RRS over 1-7 Hz).

    Args:
        min_ratio: min TRS/RRS over [1, 50] Hz.
        min_ratio_hz: where it occurs [Hz].
        max_ratio_low: max TRS/RRS over [1, 7] Hz.
        max_ratio_low_hz: where it occurs [Hz].
        n_freqs: number of log-spaced check frequencies over [1, 50] Hz.
    """

    min_ratio: float
    min_ratio_hz: float
    max_ratio_low: float
    max_ratio_low_hz: float
    n_freqs: int

    @property
    def passed(self) -> bool:
        """TRS >= RRS over 1-50 Hz and TRS <= 1.3 RRS over 1-7 Hz."""
        return self.min_ratio >= 1.0 and self.max_ratio_low <= 1.3


def check_rrs(motion: GroundMotion, rrs: RequiredSpectrum | None = None, n_freqs: int = 400,
              damping: float = 0.02) -> RrsCheck:
    """Compare the 2 %-damped spectrum of ``motion`` with ``rrs`` (default GR-63 Zone 4).

    Raises:
        MotionError: ``n_freqs`` < 2, or the RRS does not cover 1-50 Hz.
    """
    if n_freqs < 2:
        raise MotionError("check_rrs.n_freqs", n_freqs, "must be >= 2")
    r = load_rrs() if rrs is None else rrs
    f = np.geomspace(1.0, 50.0, n_freqs)
    ratio = response_spectrum(motion, f, damping) / r.at(f)
    low = f <= 7.0
    i = int(np.argmin(ratio))
    j = int(np.argmax(np.where(low, ratio, -np.inf)))
    return RrsCheck(float(ratio[i]), float(f[i]), float(ratio[j]), float(f[j]), n_freqs)
