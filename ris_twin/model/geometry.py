"""Frame geometry: bearing positions, interpolation weights, inertia and damping per bearing.

Numbering (thesis Fig. 4.2, eq 4.6): planks k = 1..N+1 stand at ``x_k = (k - 1 - N/2) l_x`` on the
X_t axis, symmetric about the top-frame centroid O. Plank k carries bearing 2k-1 at y = -l_y/2 and
bearing 2k at y = +l_y/2. Cabinet j stands on planks j and j+1, centred at
``((x_j + x_{j+1})/2, 0)`` (its centroid, where eq 5.6 evaluates the cabinet's total acceleration);
its mass centre is offset by e = (e_x, e_y).

Eq 4.6 is bilinear interpolation of the four bearing heights at the mass centre: with
``eps = (e_x/l_x, e_y/l_y)``, ``a_1 = (1-2 eps_x)(1-2 eps_y)/4`` belongs to the corner
(-l_x/2, -l_y/2), ``a_2`` to (-l_x/2, +l_y/2), ``a_3`` to (+l_x/2, -l_y/2), ``a_4`` to
(+l_x/2, +l_y/2): exactly the numbering above. The weights b_i of eq 4.8 are the sums of the a's
of the cabinets a bearing supports (exterior: one cabinet; interior: two).
"""
from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ris_twin.model.params import PlatformParams

__all__ = [
    "bearing_positions",
    "cabinet_centres",
    "interpolation_weights",
    "bearing_weights",
    "moment_of_inertia",
    "damping_coefficients",
    "rolling_resistance",
    "is_interior",
    "bearing_cabinets",
]


def plank_positions(p: PlatformParams) -> NDArray[np.float64]:
    """X_t positions of the N+1 planks (m), shape (N+1,)."""
    k = np.arange(p.n_cabinets + 1, dtype=np.float64)
    return (k - p.n_cabinets / 2.0) * p.plank_spacing


def bearing_positions(p: PlatformParams) -> NDArray[np.float64]:
    """xi_i, the top-frame coordinates of the n bowl centres (m), shape (n, 2)."""
    xs = np.repeat(plank_positions(p), 2)
    ys = np.tile([-p.bearing_spacing / 2.0, p.bearing_spacing / 2.0], p.n_cabinets + 1)
    return np.column_stack([xs, ys])


def cabinet_centres(p: PlatformParams, *, mass_centre: bool = True) -> NDArray[np.float64]:
    """Top-frame coordinates of each cabinet (m), shape (N, 2).

    Args:
        mass_centre: if True (default) the cabinet's centre of mass G_j (geometric centre + e), the
            point of eq 4.6's interpolation and eq 5.3's parallel axis; else the cabinet's centroid
            (geometric centre), the xi_j at which eq 5.6 evaluates the total acceleration
            (``response.accel_point_positions``: the thesis' a_max is at the centroid).
    """
    xs = plank_positions(p)
    centres = np.column_stack([(xs[:-1] + xs[1:]) / 2.0, np.zeros(p.n_cabinets)])
    if mass_centre:
        centres = centres + np.array([p.ecc_x, p.ecc_y])
    return centres


def interpolation_weights(p: PlatformParams) -> NDArray[np.float64]:
    """a_1..a_4 of eq 4.6 (dimensionless, sum 1), shape (4,)."""
    ex, ey = p.ecc_x / p.plank_spacing, p.ecc_y / p.bearing_spacing
    m = np.array([[1, -2, -2, 4], [1, -2, 2, -4], [1, 2, -2, -4], [1, 2, 2, 4]], dtype=np.float64) / 4.0
    return m @ np.array([1.0, ex, ey, ex * ey])


def bearing_weights(p: PlatformParams) -> NDArray[np.float64]:
    """b_i of eq 4.8, shape (n,); sum b_i = N."""
    a = interpolation_weights(p)
    b = np.zeros(p.n_bearings)
    for j in range(p.n_cabinets):
        b[2 * j: 2 * j + 4] += a
    return b


def is_interior(p: PlatformParams) -> NDArray[np.bool_]:
    """True for bearings on interior planks (i = 3..n-2 in the thesis' 1-based numbering)."""
    mask = np.ones(p.n_bearings, dtype=bool)
    mask[[0, 1, -2, -1]] = False
    return mask


def bearing_cabinets(bearing: int, n_cabinets: int) -> tuple[int, ...]:
    """The 1-based cabinets a 1-based ``bearing`` carries: its plank k = (bearing + 1) // 2 carries
    cabinets k - 1 and k (one of them on the exterior planks)."""
    plank = (bearing + 1) // 2
    return tuple(j for j in (plank - 1, plank) if 1 <= j <= n_cabinets)


def moment_of_inertia(p: PlatformParams) -> float:
    """I_O, mass moment of inertia of all cabinets about the top-frame centroid O (kg m^2).

    Eq 5.3 per cabinet, ``m (W^2 + D^2)/12`` about its own centre of mass, moved to O by the
    parallel-axis theorem with the cabinet's mass-centre position (geometric centre + e). For N = 1
    this is eq 5.3 itself: ``m (W^2 + D^2)/12 + m (e_x^2 + e_y^2)``.
    """
    m = p.cabinet_mass
    own = m * (p.cabinet_width**2 + p.cabinet_depth**2) / 12.0
    arm2 = np.sum(cabinet_centres(p, mass_centre=True) ** 2, axis=1)
    return float(np.sum(own + m * arm2))


def _c_quadratic(mass: float) -> float:
    """Eq 4.14's fit (Harvey and Gavin 2013), c = 0.000229 m^2 + 0.02884 m, m in kg, c in N s/m."""
    return 0.000229 * mass * mass + 0.02884 * mass


def damping_coefficients(p: PlatformParams) -> NDArray[np.float64]:
    """c_i per bearing (N s/m), shape (n,).

    ``calibrated`` is eq 5.5 (exterior c(m), interior 2.5 c(m)); ``theoretical`` eq 4.14 (exterior
    c(m), interior c(2m)); ``constant`` and ``rolling`` the given exterior/interior values (the
    viscous part of the rolling model, see :func:`rolling_resistance`); ``none`` zeros.
    """
    d, m = p.damping, p.cabinet_mass
    interior = is_interior(p)
    if d.model == "none":
        return np.zeros(p.n_bearings)
    if d.model in ("constant", "rolling"):
        return np.where(interior, d.c_interior, d.c_exterior).astype(np.float64)
    if d.model == "theoretical":
        return np.where(interior, _c_quadratic(2.0 * m), _c_quadratic(m))
    return np.where(interior, d.interior_factor * _c_quadratic(m), _c_quadratic(m))


def rolling_resistance(p: PlatformParams) -> NDArray[np.float64]:
    """Rolling-resistance force amplitude of each ball, ``mu_i W_i`` (N), shape (n,).

    Zero unless the damping model is ``rolling`` (elastomer-lined dishes, docs/damping.md). Each ball's
    load is ``W_i = m g b_i`` (eq 4.8) and its coefficient ``mu_i = mu_r (W_i / load_ref)^load_exponent``:
    rolling resistance proportional to the load with a coefficient that grows as the contact patch
    does (exponent 1/3 for a Hertzian contact on a viscoelastic layer).
    """
    d = p.damping
    if d.model != "rolling" or d.mu_r == 0.0:
        return np.zeros(p.n_bearings)
    w = p.cabinet_mass * p.gravity * bearing_weights(p)
    return d.mu_r * np.power(np.maximum(w, 0.0) / d.load_ref, d.load_exponent) * w
