"""Exact end conditions of trapezoidal integration (shared by the pulse and the synthetic record).

``GroundMotion.velocity()`` and ``displacement()`` integrate with the cumulative trapezoid rule, so
the final velocity and displacement are linear functionals of the samples. Adding a combination of
two basis shapes and solving a 2x2 system sets both end values exactly (to round-off).
"""
from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ris_twin.motion.ground_motion import cumulative_trapezoid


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


class DriftRemover:
    """Baseline correction: subtract the slow drift of the displacement, then zero the ends.

    The correction is ``weight(t) * sum_k c_k P_k(s)`` (Legendre polynomials ``P_k`` of
    ``s = 2 t / T - 1``, k <= ``degree``). First ``fix_ends`` (with k = 0, 1) sets the end velocity
    and displacement to zero; then the k >= 2 shapes, each made end-neutral the same way, are
    fitted by least squares to the displacement and subtracted, so the ends stay exact. With
    ``weight`` a smooth envelope, zero at both ends, the correction only holds periods longer than
    about ``2 T / degree``. The basis and its pseudo-inverse are built once.

    Args:
        weight: envelope, shape (n,).
        dt: sample interval [s].
        degree: highest Legendre degree (>= 1).
    """

    def __init__(self, weight: NDArray[np.float64], dt: float, degree: int) -> None:
        s = np.linspace(-1.0, 1.0, weight.size)
        basis = [weight * np.polynomial.legendre.Legendre.basis(k)(s) for k in range(degree + 1)]
        self._dt = dt
        self._b0, self._b1 = basis[0], basis[1]
        shapes = [fix_ends(b, dt, self._b0, self._b1) for b in basis[2:]]
        self._shapes = np.column_stack(shapes) if shapes else np.zeros((weight.size, 0))
        if shapes:
            self._pinv = np.linalg.pinv(np.column_stack([self._disp(b) for b in shapes]))

    def _disp(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        v = cumulative_trapezoid(x, dx=self._dt, initial=0.0)
        return cumulative_trapezoid(v, dx=self._dt, initial=0.0)

    def __call__(self, a: NDArray[np.float64]) -> NDArray[np.float64]:
        """The corrected acceleration, shape (n,): end velocity and displacement zero."""
        a0 = fix_ends(a, self._dt, self._b0, self._b1)
        if self._shapes.shape[1] == 0:
            return a0
        return a0 - self._shapes @ (self._pinv @ self._disp(a0))
