"""The ground (shake-table) acceleration record: uniform samples in m/s^2."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ris_twin.motion.errors import MotionError


def cumulative_trapezoid(y: NDArray[np.float64], dx: float, initial: float = 0.0) -> NDArray[np.float64]:
    """Cumulative trapezoidal integral (same result as scipy.integrate.cumulative_trapezoid with
    ``initial=0``); here so that importing ris_twin.motion does not pay scipy.integrate's 0.5 s."""
    out = np.empty(len(y), dtype=np.float64)
    out[0] = initial
    np.cumsum(0.5 * dx * (y[1:] + y[:-1]), out=out[1:])
    if initial:
        out[1:] += initial
    return out

__all__ = ["G", "GroundMotion"]

G = 9.80665
"""Standard gravity [m/s^2]; converts records given in g (PEER AT2, ``*_g`` columns)."""


def _grid(dt: float, duration: float) -> NDArray[np.float64]:
    """Times 0, dt, ..., duration (the last one within 1e-9 dt of ``duration``)."""
    n = int(math.floor(duration / dt + 1e-9)) + 1
    return np.arange(n, dtype=np.float64) * dt


@dataclass(frozen=True, slots=True)
class GroundMotion:
    """A uniformly sampled ground acceleration record.

    Args:
        ag: acceleration samples, shape (n,), m/s^2; stored as a read-only float64 copy.
        dt: sample interval [s], > 0.
        name: short label (``IELC180``, ``pulse``).
        source: file path or generator description.
        t0: time of the first sample [s].

    Raises:
        MotionError: ``ag`` not 1-D, fewer than 2 samples or not finite; ``dt`` not > 0.
    """

    ag: NDArray[np.float64] = field(repr=False)
    dt: float
    name: str
    source: str
    t0: float = 0.0

    def __post_init__(self) -> None:
        try:
            arr = np.array(self.ag, dtype=np.float64)
        except (TypeError, ValueError):
            raise MotionError("GroundMotion.ag", type(self.ag).__name__,
                              "must be an array of numbers", self.source) from None
        if arr.ndim != 1:
            raise MotionError("GroundMotion.ag", arr.shape, "must be 1-D, shape (n,)", self.source)
        if arr.size < 2:
            raise MotionError("GroundMotion.ag", arr.size, "must have n >= 2 samples", self.source)
        if not np.all(np.isfinite(arr)):
            bad = int(np.flatnonzero(~np.isfinite(arr))[0])
            raise MotionError(f"GroundMotion.ag[{bad}]", float(arr[bad]), "must be finite",
                              self.source)
        if not (math.isfinite(self.dt) and self.dt > 0):
            raise MotionError("GroundMotion.dt", self.dt, "must be finite and > 0", self.source)
        if not math.isfinite(self.t0):
            raise MotionError("GroundMotion.t0", self.t0, "must be finite", self.source)
        arr.flags.writeable = False
        object.__setattr__(self, "ag", arr)
        object.__setattr__(self, "dt", float(self.dt))
        object.__setattr__(self, "t0", float(self.t0))

    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.ag.size)

    @property
    def t(self) -> NDArray[np.float64]:
        """Sample times t0 + k dt, shape (n,), s."""
        return self.t0 + np.arange(self.n, dtype=np.float64) * self.dt

    @property
    def duration(self) -> float:
        """Time from the first to the last sample, (n - 1) dt [s]."""
        return (self.n - 1) * self.dt

    @property
    def pga(self) -> float:
        """Peak ground acceleration max |ag| [m/s^2]."""
        return float(np.max(np.abs(self.ag)))

    @property
    def pga_g(self) -> float:
        """Peak ground acceleration [g]."""
        return self.pga / G

    def _like(self, ag: NDArray[np.float64], dt: float | None = None, name: str | None = None
              ) -> GroundMotion:
        return GroundMotion(ag, self.dt if dt is None else dt, self.name if name is None else name,
                            self.source, self.t0)

    def scaled(self, percent: float) -> GroundMotion:
        """The record scaled to ``percent`` % (100 = unchanged; thesis scales 25-125 %).

        Raises:
            MotionError: ``percent`` not finite or negative.
        """
        if not (math.isfinite(percent) and percent >= 0):
            raise MotionError("scale.percent", percent, "must be finite and >= 0", self.source)
        return self._like(self.ag * (percent / 100.0), name=f"{self.name}@{percent:g}%")

    def resampled(self, dt: float) -> GroundMotion:
        """The record on a new sample interval over the same span, by linear interpolation.

        No anti-alias filter is applied: downsample only records without content above the new
        Nyquist frequency.

        Raises:
            MotionError: ``dt`` not finite and > 0.
        """
        if not (math.isfinite(dt) and dt > 0):
            raise MotionError("resample.dt", dt, "must be finite and > 0", self.source)
        tt = _grid(dt, self.duration)
        return self._like(np.interp(tt, tt[0] + np.arange(self.n) * self.dt, self.ag), dt=dt)

    def with_duration(self, seconds: float) -> GroundMotion:
        """The record truncated or zero-padded so that its ``duration`` is ``seconds``.

        Raises:
            MotionError: ``seconds`` not finite or shorter than one sample interval.
        """
        if not (math.isfinite(seconds) and seconds >= self.dt * (1 - 1e-9)):
            raise MotionError("with_duration.seconds", seconds, f"must be finite and >= dt = "
                              f"{self.dt:g} s", self.source)
        n = int(math.floor(seconds / self.dt + 1e-9)) + 1
        ag = np.zeros(n)
        m = min(n, self.n)
        ag[:m] = self.ag[:m]
        return self._like(ag)

    def accel_at(self, t: NDArray[np.float64] | float) -> NDArray[np.float64]:
        """Acceleration at times ``t`` [s] (any shape), m/s^2.

        Linear between samples, exact at samples, zero before ``t0`` and after the last sample.
        """
        tt = np.asarray(t, dtype=np.float64)
        return np.interp(tt, self.t, self.ag, left=0.0, right=0.0)

    def on_grid(self, dt: float, duration: float) -> NDArray[np.float64]:
        """Acceleration at the times 0, dt, ..., duration (same clock as ``t``), shape (m,), m/s^2.

        Raises:
            MotionError: ``dt`` not > 0 or ``duration`` negative.
        """
        if not (math.isfinite(dt) and dt > 0):
            raise MotionError("on_grid.dt", dt, "must be finite and > 0", self.source)
        if not (math.isfinite(duration) and duration >= 0):
            raise MotionError("on_grid.duration", duration, "must be finite and >= 0", self.source)
        return self.accel_at(_grid(dt, duration))

    def velocity(self) -> NDArray[np.float64]:
        """Ground velocity by cumulative trapezoidal integration from rest, shape (n,), m/s."""
        return cumulative_trapezoid(self.ag, dx=self.dt, initial=0.0)

    def displacement(self) -> NDArray[np.float64]:
        """Ground (table) displacement, trapezoidal integral of ``velocity()``, shape (n,), m."""
        return cumulative_trapezoid(self.velocity(), dx=self.dt, initial=0.0)

    def last_significant_time(self, fraction: float = 0.01) -> float:
        """Time [s] of the last sample with |ag| >= fraction * PGA.

        Raises:
            MotionError: ``fraction`` not in (0, 1].
        """
        if not (0 < fraction <= 1):
            raise MotionError("last_significant_time.fraction", fraction, "must be in (0, 1]",
                              self.source)
        idx = np.flatnonzero(np.abs(self.ag) >= fraction * self.pga)
        return float(self.t0 + idx[-1] * self.dt)
