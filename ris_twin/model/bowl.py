"""The bowl profile: height eta(r) and gradient eta'(r) of eq 4.13 (calibrated values: eq 5.4).

The printed gradient (eq 4.13)::

    eta'(r) = r / sqrt(R^2 - r^2)        r <= r*            (spherical centre)
            = s                          r* < r <= r_max    (cone)
            = s1 (r - r_max) + s         r > r_max          (lip, a stiff "impact" spring)

The height is its integral (eta(0) = 0), needed for the potential energy (eq 4.7) and the
energy-conservation checks. The restoring forces of eq 4.12 need ``eta'(r) r_hat``; with
``g(r) = eta'(r) / r`` this is ``g(r) * r_vec``, and ``g(0) = 1/R`` is finite (the spherical centre),
so the force is finite and smooth at r = 0 — no unit vector of a zero vector is ever formed.

Note the tiny slope mismatch at r* of eq 5.4: the sphere's slope there is
``1.201/sqrt(12.7^2 - 1.201^2) = 0.094990`` against ``s = 0.095`` (a 1e-5 step). It is kept as
printed; eta is the exact integral of the piecewise gradient, so energy stays consistent.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ris_twin.model.params import BowlParams

__all__ = ["gradient", "gradient_over_r", "height"]


def gradient(bowl: BowlParams, r: ArrayLike) -> NDArray[np.float64]:
    """eta'(r), eq 4.13 (dimensionless). ``r`` in m, r >= 0, any shape."""
    r = np.asarray(r, dtype=np.float64)
    R, rs, s, rm, s1 = bowl.radius, bowl.r_star, bowl.slope, bowl.r_max, bowl.lip_slope
    sphere = r / np.sqrt(np.maximum(R * R - np.minimum(r, rs) ** 2, 1e-300))
    return np.where(r <= rs, sphere, np.where(r <= rm, s, s1 * (r - rm) + s))


def gradient_over_r(bowl: BowlParams, r: ArrayLike) -> NDArray[np.float64]:
    """g(r) = eta'(r) / r (1/m), finite at r = 0 where it is 1/R."""
    r = np.asarray(r, dtype=np.float64)
    rs = bowl.r_star
    safe = np.where(r <= rs, 1.0, r)
    sphere = 1.0 / np.sqrt(bowl.radius**2 - np.minimum(r, rs) ** 2)
    return np.where(r <= rs, sphere, gradient(bowl, r) / safe)


def height(bowl: BowlParams, r: ArrayLike) -> NDArray[np.float64]:
    """eta(r) (m), the integral of eq 4.13 from 0, continuous, eta(0) = 0."""
    r = np.asarray(r, dtype=np.float64)
    R, rs, s, rm, s1 = bowl.radius, bowl.r_star, bowl.slope, bowl.r_max, bowl.lip_slope
    h_star = R - np.sqrt(R * R - rs * rs)
    h_max = h_star + s * (rm - rs)
    sphere = R - np.sqrt(R * R - np.minimum(r, rs) ** 2)
    cone = h_star + s * (r - rs)
    lip = h_max + s * (r - rm) + 0.5 * s1 * (r - rm) ** 2
    return np.where(r <= rs, sphere, np.where(r <= rm, cone, lip))
