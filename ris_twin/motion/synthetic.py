"""A VERTEQ-II-like synthetic floor motion, spectrum-compatible with GR-63-CORE Zone 4.

The Telcordia VERTEQ-II waveform (thesis Ch. 2.2.4, Fig. 2.6) is not public. ``make_verteq2_like``
builds a stand-in deterministically from a seed:

1. seeded Gaussian white noise times a floor-motion envelope (quadratic build-up, strong part,
   exponential decay, cosine taper to zero at the end);
2. iterative frequency-domain spectral matching: the Fourier amplitudes are multiplied by
   ``(target / PSA) ** gain`` interpolated in log frequency, where PSA is the 2 %-damped
   pseudo-spectral acceleration from pyrotd (``spectrum.psa_g``). No well-established spectral
   matching library is on PyPI (RSPMatch is Fortran, not packaged; ``reqpy-m`` 0.4, 2026, is a
   young 0.x research package), so rather than a new dependency this is a plain loop around
   pyrotd. The target is ``margin x RRS`` from ``f_follow`` (0.95 Hz) to 50 Hz;
   below ``f_follow`` it keeps falling as ``(f / f_follow) ** low_slope`` under the RRS shape, so
   the table displacement stays within the stroke; above ``f_top`` the content is cut off;
3. after every pass, the local RMS (1 s Hann window) is pulled back to the envelope (the
   frequency-domain scaling smears it), and an exact baseline correction (envelope x Legendre
   polynomials fitted to the displacement drift, see ``_ends.DriftRemover``) makes the final
   velocity and displacement zero; the spectrum is then re-checked by the next pass;
4. above 7 Hz the RRS is only a floor, so a high-frequency boost of the target (smoothstep from
   7 to 12 Hz) is adjusted every pass to bring the PGA to ``pga_g`` (1.55 g, thesis: "in excess
   of 1.5g"); a last uniform scaling (a fraction of a percent) sets it exactly.

The shipped record ``ris_twin/data/verteq2_like.csv`` is ``tools/make_verteq2.py --seed 2``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ris_twin.motion._ends import DriftRemover
from ris_twin.motion.errors import MotionError
from ris_twin.motion.ground_motion import G, GroundMotion
from ris_twin.motion.records import read_csv
from ris_twin.motion.spectrum import RequiredSpectrum, load_rrs, psa_g

__all__ = ["SyntheticParams", "VERTEQ2_PATH", "envelope", "make_verteq2_like", "verteq2",
           "write_csv"]

VERTEQ2_PATH = Path(__file__).resolve().parent.parent / "data" / "verteq2_like.csv"
"""The shipped VERTEQ-II-like record (``t,ag_g``)."""


@dataclass(frozen=True, slots=True)
class SyntheticParams:
    """Settings of the spectrum-compatible generator (defaults make the shipped record).

    Args:
        seed: seed of ``numpy.random.default_rng``.
        dt: sample interval [s] (1/256 s: 256 Hz, five samples per 50 Hz cycle).
        duration: record duration [s].
        rise: end of the quadratic build-up [s].
        strong_end: end of the strong part [s].
        decay_to: envelope value at ``duration - taper`` (exponential decay).
        taper: length of the final cosine taper [s].
        start_taper: length of the initial cosine taper [s] (the table starts at rest).
        damping: oscillator damping of the matched spectrum.
        margin: target = margin x RRS between ``f_follow`` and 50 Hz.
        f_follow: below this frequency [Hz] the target falls below the RRS.
        low_slope: log-log slope of target / RRS below ``f_follow``.
        f_top: highest matched frequency [Hz]; content above is cut off by ``1.3 f_top``.
        iterations: matching passes.
        gain: exponent applied to the spectrum ratio in each pass (under-relaxation).
        n_freqs: matching frequencies, log-spaced from ``f_low`` to ``f_top``.
        f_low: lowest matching frequency [Hz]; a high-pass removes content below it.
        drift_degree: Legendre degree of the baseline (drift) correction.
        rms_window: Hann window [s] of the local RMS that is pulled towards the envelope.
        reshape: exponent of that pull in each pass (1: full, 0: none).
        reshape_share: share of the passes (the first ones) that pull the envelope.
        n_dense: extra matching frequencies, log-spaced over 1-7.5 Hz (the 1.3 x band).
        pga_g: final uniform scaling to this PGA [g] (``None``: no scaling); the spectrum scales
            by the same factor (a fraction of a percent for the defaults).
    """

    seed: int = 2
    dt: float = 1.0 / 256.0
    duration: float = 30.0
    rise: float = 3.0
    strong_end: float = 18.0
    decay_to: float = 0.08
    taper: float = 1.5
    start_taper: float = 0.25
    damping: float = 0.02
    margin: float = 1.13
    f_follow: float = 0.95
    low_slope: float = 6.0
    f_top: float = 60.0
    iterations: int = 36
    gain: float = 0.8
    n_freqs: int = 300
    f_low: float = 0.3
    drift_degree: int = 12
    n_dense: int = 200
    pga_g: float | None = 1.55
    rms_window: float = 1.0
    reshape: float = 1.0
    reshape_share: float = 0.6

    def __post_init__(self) -> None:
        checks = (
            ("dt", 0 < self.dt <= 1 / 128, "must be in (0, 1/128] s"),
            ("duration", 5 <= self.duration <= 120, "must be in [5, 120] s"),
            ("rise", 0 < self.rise < self.strong_end, "must be in (0, strong_end)"),
            ("strong_end", self.strong_end < self.duration - self.taper,
             "must be < duration - taper"),
            ("decay_to", 0 < self.decay_to <= 1, "must be in (0, 1]"),
            ("taper", 0 < self.taper < self.duration / 4, "must be in (0, duration/4)"),
            ("start_taper", 0 < self.start_taper < self.rise, "must be in (0, rise) s"),
            ("damping", 0 < self.damping < 1, "must be in (0, 1)"),
            ("margin", 1 <= self.margin <= 1.3, "must be in [1, 1.3]"),
            ("f_follow", 0.3 <= self.f_follow <= 1.0, "must be in [0.3, 1] Hz"),
            ("low_slope", 0 <= self.low_slope <= 6, "must be in [0, 6]"),
            ("f_top", 50 <= self.f_top <= 0.3 / self.dt, "must be in [50, 0.3/dt] Hz"),
            ("iterations", 1 <= self.iterations <= 200, "must be in [1, 200]"),
            ("gain", 0 < self.gain <= 1, "must be in (0, 1]"),
            ("n_freqs", 20 <= self.n_freqs <= 2000, "must be in [20, 2000]"),
            ("drift_degree", 1 <= self.drift_degree <= 20, "must be in [1, 20]"),
            ("rms_window", 0.1 <= self.rms_window <= 5, "must be in [0.1, 5] s"),
            ("reshape", 0 <= self.reshape <= 1, "must be in [0, 1]"),
            ("reshape_share", 0 <= self.reshape_share <= 1, "must be in [0, 1]"),
            ("n_dense", 0 <= self.n_dense <= 2000, "must be in [0, 2000]"),
            ("pga_g", self.pga_g is None or 0.1 <= self.pga_g <= 5, "must be None or in [0.1, 5]"),
            ("f_low", 0.05 <= self.f_low < self.f_follow, "must be in [0.05, f_follow) Hz"),
        )
        for name, ok, rule in checks:
            if not ok:
                raise MotionError(f"SyntheticParams.{name}", getattr(self, name), rule)


def envelope(t: NDArray[np.float64], p: SyntheticParams) -> NDArray[np.float64]:
    """Floor-motion envelope in [0, 1] at times ``t`` [s], shape like ``t``."""
    t_tap = p.duration - p.taper
    rate = -math.log(p.decay_to) / (t_tap - p.strong_end)
    env = np.where(t < p.rise, (t / p.rise) ** 2, 1.0)
    env = np.where(t > p.strong_end, np.exp(-rate * (t - p.strong_end)), env)
    tail = np.clip((t - t_tap) / p.taper, 0.0, 1.0)
    return env * 0.5 * (1 + np.cos(math.pi * tail))


def _smooth(x: NDArray[np.float64], width: int) -> NDArray[np.float64]:
    w = np.hanning(width + 2)[1:-1]
    return np.convolve(x, w / w.sum(), mode="same")


def _reshape(a: NDArray[np.float64], env: NDArray[np.float64], strong: NDArray[np.bool_],
             width: int, power: float) -> NDArray[np.float64]:
    """Pull the local RMS of ``a`` (Hann window of ``width`` samples) towards ``env``."""
    rms = np.sqrt(_smooth(a * a, width))
    level = float(np.median(rms[strong]))
    ratio = env * level / np.maximum(rms, 1e-6 * level)
    return a * _smooth(np.clip(ratio, 0.0, 4.0), width) ** power


def _pga(a: NDArray[np.float64]) -> float:
    return float(np.max(np.abs(a))) * G


def _target_g(f: NDArray[np.float64], rrs: RequiredSpectrum, p: SyntheticParams
              ) -> NDArray[np.float64]:
    """margin x RRS, falling as (f/f_follow)**low_slope below f_follow; RRS extended log-log."""
    lo, hi = rrs.freqs_hz[0], rrs.freqs_hz[-1]
    base = rrs.at(np.clip(f, lo, hi))
    slope = math.log(rrs.accel_g[1] / rrs.accel_g[0]) / math.log(rrs.freqs_hz[1] / lo)
    base = np.where(f < lo, rrs.accel_g[0] * (f / lo) ** slope, base)
    return p.margin * base * np.where(f < p.f_follow, (f / p.f_follow) ** p.low_slope, 1.0)


def make_verteq2_like(params: SyntheticParams | None = None,
                      rrs: RequiredSpectrum | None = None) -> GroundMotion:
    """Generate the spectrum-compatible record (deterministic for given params and RRS).

    Args:
        params: generator settings; the defaults give the shipped record.
        rrs: required response spectrum; default GR-63 Zone 4 (``load_rrs()``).

    Returns:
        The record, acceleration in m/s^2, starting at t = 0.
    """
    p = SyntheticParams() if params is None else params
    r = load_rrs() if rrs is None else rrs
    n = int(round(p.duration / p.dt)) + 1
    t = np.arange(n) * p.dt
    env = envelope(t, p)
    rng = np.random.default_rng(p.seed)
    a = rng.standard_normal(n) * env
    fm = np.unique(np.concatenate([np.geomspace(p.f_low, p.f_top, p.n_freqs),
                                   np.geomspace(1.0, 7.5, p.n_dense)]))
    target = _target_g(fm, r, p)
    n_fft = 1 << (2 * n - 1).bit_length()
    fb = np.fft.rfftfreq(n_fft, p.dt)
    lf = np.log(np.maximum(fb, 1e-6))
    cut = np.clip((1.3 * p.f_top - fb) / (0.3 * p.f_top), 0.0, 1.0)  # linear roll-off to 1.3 f_top
    hp = 1.0 / (1.0 + (p.f_low / np.maximum(fb, 1e-9)) ** 8)  # drift below f_low
    strong = (t >= p.rise) & (t <= p.strong_end)
    start_taper = 0.5 * (1 - np.cos(math.pi * np.clip(t / p.start_taper, 0.0, 1.0)))
    width = int(round(p.rms_window / p.dt))
    drift = DriftRemover(env, p.dt, p.drift_degree)
    # above 7 Hz the RRS is only a floor: a boost there, adjusted every pass, steers the PGA
    x = np.clip(np.log(fm / 7.0) / math.log(12.0 / 7.0), 0.0, 1.0)
    hf_shape = x * x * (3 - 2 * x)
    boost = 1.0
    n_shape = int(round(p.reshape_share * p.iterations))
    for it in range(p.iterations):
        if p.pga_g is not None and it > 0:
            boost = min(max(boost * (p.pga_g * G / _pga(a)) ** 2, 1.0), 4.0)
        tgt = target * (1.0 + (boost - 1.0) * hf_shape)
        ratio = (tgt / psa_g(a, p.dt, fm, p.damping)) ** p.gain
        gain_b = np.exp(np.interp(lf, np.log(fm), np.log(ratio))) * cut * hp
        a = np.fft.irfft(np.fft.rfft(a, n_fft) * gain_b, n_fft)[:n]
        if it < n_shape:
            a = _reshape(a, env, strong, width, p.reshape)
        a = drift(a * start_taper * (env > 0))
    if p.pga_g is not None:
        a *= p.pga_g / float(np.max(np.abs(a)))
    return GroundMotion(a * G, p.dt, "verteq2_like",
                        f"ris_twin.motion.make_verteq2_like(seed={p.seed})")


def write_csv(motion: GroundMotion, path: str | Path) -> None:
    """Write ``t,ag_g`` rows (time to 1e-9 s, acceleration to 9 significant digits in g)."""
    lines = ["t,ag_g"]
    lines += [f"{ti:.9f},{ai:.8e}" for ti, ai in zip(motion.t, np.asarray(motion.ag) / G)]
    Path(path).write_text("\n".join(lines) + "\n", encoding="utf-8", newline="\n")


def verteq2() -> GroundMotion:
    """The shipped VERTEQ-II-like Zone 4 record (30 s, 256 Hz) from ``VERTEQ2_PATH``."""
    m = read_csv(VERTEQ2_PATH)
    return GroundMotion(m.ag, m.dt, "verteq2_like", m.source, m.t0)
