"""Exact end conditions of trapezoidal integration (shared by the pulse and the synthetic record).

``GroundMotion.velocity()`` and ``displacement()`` integrate with the cumulative trapezoid rule, so
the final velocity and displacement are linear functionals of the samples. Adding a combination of
two basis shapes and solving a 2x2 system sets both end values exactly (to round-off).
"""
from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import cumulative_trapezoid


def end_values(a: NDArray[np.float64], dt: float) -> tuple[float, float]:
    """(final velocity [m/s], final displacement [m]) of ``a`` [m/s^2] from rest."""
    v = cumulative_trapezoid(a, dx=dt, initial=0.0)
    d = cumulative_trapezoid(v, dx=dt, initial=0.0)
    return float(v[-1]), float(d[-1])


def fix_ends(a: NDArray[np.float64], dt: float, b1: NDArray[np.float64],
             b2: NDArray[np.float64], v_end: float = 0.0, d_end: float = 0.0
             ) -> NDArray[np.float64]:
    """``a + c1 b1 + c2 b2`` with the final velocity ``v_end`` and displacement ``d_end``.

    Args:
        a, b1, b2: shape (n,) samples; b1 and b2 must give independent end values.
        dt: sample interval [s].
        v_end: wanted final velocity [m/s].
        d_end: wanted final displacement [m].
    """
    va, da = end_values(a, dt)
    v1, d1 = end_values(b1, dt)
    v2, d2 = end_values(b2, dt)
    c = np.linalg.solve(np.array([[v1, v2], [d1, d2]]), np.array([v_end - va, d_end - da]))
    out = a + c[0] * b1 + c[1] * b2
    # one Newton pass removes the round-off of the first solve
    va, da = end_values(out, dt)
    c = np.linalg.solve(np.array([[v1, v2], [d1, d2]]), np.array([v_end - va, d_end - da]))
    return out + c[0] * b1 + c[1] * b2
