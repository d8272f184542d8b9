"""Sampled ground acceleration as the integrators see it: linear between samples, zero after.

The model does not import ``ris_twin.motion`` (dependencies point down); the motion package turns
records into an :class:`Excitation` of table-axis components.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ris_twin.model.errors import ParameterError

__all__ = ["Excitation"]


@dataclass(frozen=True, slots=True)
class Excitation:
    """Uniformly sampled table acceleration in the bottom-frame axes.

    Attributes:
        dt: sample interval (s).
        ag: (m, 2) samples [u_gx'', u_gy''] (m/s^2) at t = t0 + k dt.
        t0: time of the first sample (s); zero input before it.
    """

    dt: float
    ag: NDArray[np.float64]
    t0: float = 0.0
    name: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        ag = np.ascontiguousarray(np.asarray(self.ag, dtype=np.float64))
        if ag.ndim == 1:
            raise ParameterError("Excitation.ag", ag.shape, "must have shape (m, 2): table-axis components")
        if ag.ndim != 2 or ag.shape[1] != 2 or ag.shape[0] < 1:
            raise ParameterError("Excitation.ag", ag.shape, "must have shape (m, 2) with m >= 1")
        if not np.all(np.isfinite(ag)):
            bad = int(np.flatnonzero(~np.isfinite(ag).all(axis=1))[0])
            raise ParameterError(f"Excitation.ag[{bad}]", ag[bad].tolist(), "samples must be finite")
        if not (np.isfinite(self.dt) and self.dt > 0):
            raise ParameterError("Excitation.dt", self.dt, "must be a finite time step > 0 s")
        object.__setattr__(self, "ag", ag)

    @property
    def t_end(self) -> float:
        """Time of the last sample (s)."""
        return self.t0 + (self.ag.shape[0] - 1) * self.dt

    def at(self, t: NDArray[np.float64] | float) -> NDArray[np.float64]:
        """Linear interpolation at times ``t``; zero before t0 and after the last sample. (..., 2)."""
        t = np.asarray(t, dtype=np.float64)
        ts = self.t0 + self.dt * np.arange(self.ag.shape[0])
        out = np.stack([np.interp(t, ts, self.ag[:, j], left=0.0, right=0.0) for j in range(2)], axis=-1)
        return out

    def on_grid(self, h: float, n_steps: int) -> NDArray[np.float64]:
        """Samples at t = 0, h, ..., n_steps h, shape (n_steps + 1, 2)."""
        return self.at(h * np.arange(n_steps + 1))

    def breakpoints(self) -> NDArray[np.float64]:
        """Sample times where the interpolated input changes slope (the reference solver stops there)."""
        a = np.vstack([np.zeros((1, 2)), self.ag, np.zeros((1, 2))])
        kink = np.any(np.abs(a[2:] - 2.0 * a[1:-1] + a[:-2]) > 0.0, axis=1)
        return self.t0 + self.dt * np.flatnonzero(kink)
