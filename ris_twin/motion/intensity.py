"""Intensity measures of a ground motion, and the isolator's effective period they are taken at.

Three measures of a record: its scale in % (as the thesis), its PGA, and its 5 %-damped pseudo-spectral
acceleration ``Sa(T_eff)`` at the isolator's effective period. All three are linear in the scale, so the
IM of a trial at ``scale`` % is ``scale / 100`` times the record's IM (the record's IM is the 100 % one;
a normalised set record's is its IM after normalisation).

Effective period. The rolling isolator's restoring force comes from the bowl slope (eq 4.13): a spherical
cap of radius R near the centre (r <= r*) and a cone of slope s beyond, so the period depends on the
amplitude (about 2 pi sqrt(2 R / g) at small amplitude, then growing as sqrt(amplitude) on the cone).
``T_eff`` is the free-vibration period of the planar single-degree model (thesis eq 1.1)::

    M u'' + M g eta'(u / 2) = -M u_g''        (u the platform displacement, r = u / 2 the ball position)

at the reference amplitude ``u_ref = 2 r_max``, the platform displacement at which the balls reach the
lip (the thesis' 18 cm displacement capacity, Ch. 5.5.2): the study's limit state is impact, so the
period that matters is the one of a swing that just reaches it. It is computed exactly from the bowl
profile as the quarter-period integral of the undamped oscillator::

    T(A) = 4 int_0^A du / sqrt(2 (V(A) - V(u))),    V(u) = 2 g eta(u / 2)

(u = A sin(theta) removes the end singularity; the test integrates the ODE and agrees to 1e-8).
Closed forms: on the sphere at small amplitude ``T = 2 pi sqrt(2 R / g)``; on a pure cone (r* = 0)
``T = 4 sqrt(2 A / (g s))`` for the platform amplitude A. Damping is left out (the period is a property
of the bowl). For the ``single`` preset (R = 0.127 m, r* = 0.01201 m, s = 0.095, r_max = 0.09 m,
g = 9.81 m/s^2): ``T_eff = T(0.18 m) = 2.488 s`` (small-amplitude 1.011 s; the pure-cone formula gives 2.486 s). Amplitudes past
u_ref are refused: there the balls are on the lip, the model's stiff impact spring, not the isolator.

References:
    FEMA P695 (2009), Appendix A: Sa(T) of normalised records.
    pyrotd (A. Kottke), ``calc_spec_accels``.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from ris_twin.motion.errors import MotionError
from ris_twin.motion.ground_motion import G, GroundMotion
from ris_twin.motion.recordset import NORMALISED_SUFFIX, RECORD_SETS, SOURCE_PREFIX, record_set_table
from ris_twin.motion.spectrum import psa_g

if TYPE_CHECKING:
    import pandas as pd

    from ris_twin.model import PlatformParams

__all__ = ["effective_period_note", "isolator_period", "pga_g", "pgv_m_s", "record_intensities",
           "reference_amplitude", "sa_g"]

DAMPING = 0.05
"""Oscillator damping of ``Sa`` (FEMA P695, ASCE 7)."""


def pga_g(motion: GroundMotion) -> float:
    """Peak ground acceleration max |ag| [g]."""
    return motion.pga_g


def pgv_m_s(motion: GroundMotion) -> float:
    """Peak ground velocity max |v| [m/s], v the trapezoidal integral of ag from rest."""
    return float(np.max(np.abs(motion.velocity())))


def sa_g(motion: GroundMotion, period_s: float, damping: float = DAMPING) -> float:
    """Pseudo-spectral acceleration [g] of ``motion`` at ``period_s`` (5 %-damped by default).

    pyrotd on the record zero-padded by three decay time constants (as :func:`response_spectrum`).

    Raises:
        MotionError: ``period_s`` not finite and > 0, or ``damping`` not in (0, 1).
    """
    if not (math.isfinite(period_s) and period_s > 0):
        raise MotionError("sa_g.period_s", period_s, "must be finite and > 0 s")
    if not (0 < damping < 1):
        raise MotionError("sa_g.damping", damping, "must be in (0, 1)")
    return float(psa_g(np.asarray(motion.ag) / G, motion.dt, np.array([1.0 / period_s]), damping)[0])


def reference_amplitude(params: PlatformParams) -> float:
    """u_ref = 2 r_max [m]: the platform displacement at which the balls reach the lip (impact)."""
    return 2.0 * params.bowl.r_max


def isolator_period(params: PlatformParams, amplitude_m: float | None = None) -> float:
    """Free-vibration period [s] of the planar single-degree model (eq 1.1) swinging at ``amplitude_m``.

    ``T(A) = 4 int_0^A du / sqrt(2 (V(A) - V(u)))``, ``V(u) = 2 g eta(u/2)`` (eta of eq 4.13), taken with
    u = A sin(theta), split where the ball crosses r*, the height drop formed without cancellation.

    Args:
        params: the platform (its bowl and gravity; mass and damping do not enter).
        amplitude_m: platform amplitude A [m], in (0, 2 r_max]; ``None``: :func:`reference_amplitude`.

    Raises:
        MotionError: ``amplitude_m`` not finite, not > 0, or past 2 r_max (the lip: the impact spring).
    """
    from scipy.integrate import quad

    amp = reference_amplitude(params) if amplitude_m is None else amplitude_m
    u_ref = reference_amplitude(params)
    if not (isinstance(amp, (int, float)) and math.isfinite(amp) and 0 < amp <= u_ref * (1 + 1e-12)):
        raise MotionError("isolator_period.amplitude_m", amp, f"must be in (0, 2 r_max] = (0, {u_ref:g}] m "
                          "(past it the balls are on the lip, the impact spring)")
    bowl, g = params.bowl, params.gravity
    amp = min(float(amp), u_ref)

    def integrand(theta: float) -> float:
        drop = _drop(bowl.radius, bowl.r_star, bowl.slope, amp / 2.0, theta)
        return amp * math.cos(theta) / math.sqrt(4.0 * g * drop) if drop > 0 else 0.0

    kinks = [math.asin(2.0 * bowl.r_star / amp)] if 0 < 2.0 * bowl.r_star < amp else []
    edges = [0.0, *kinks, math.pi / 2]
    quarter = sum(quad(integrand, a, b, epsabs=0.0, epsrel=1e-12, limit=200)[0] for a, b in zip(edges, edges[1:]))
    return 4.0 * quarter


def _drop(radius: float, r_star: float, slope: float, b: float, theta: float) -> float:
    """eta(b) - eta(b sin theta) [m] for b <= r_max (eq 4.13 without the lip), free of cancellation.

    With a = b sin(theta) and b - a = b cos^2(theta) / (1 + sin(theta)): on the sphere
    eta(c) - eta(a) = (c - a)(c + a) / (sqrt(R^2 - a^2) + sqrt(R^2 - c^2)), on the cone s (b - a); the
    plain difference of :func:`ris_twin.model.bowl.height` loses up to 1e-9 of it near the turning point.
    """
    a = b * math.sin(theta)
    d = b * math.cos(theta) ** 2 / (1.0 + math.sin(theta))  # b - a
    out = 0.0
    if a < r_star:
        c = min(b, r_star)
        ca = d if c == b else r_star - a
        out += ca * (c + a) / (math.sqrt(radius * radius - a * a) + math.sqrt(radius * radius - c * c))
    if b > r_star:
        out += slope * (d if a >= r_star else b - r_star)
    return out


def effective_period_note(params: PlatformParams) -> str:
    """One line for results files: which effective period, its value and why."""
    u = reference_amplitude(params)
    b = params.bowl
    return (f"T_eff = {isolator_period(params):.3f} s: free-vibration period of the planar single-degree model "
            f"(eq 1.1) at the platform amplitude u_ref = 2 r_max = {u:.3f} m, where the balls reach the lip "
            f"(impact, the study's limit state); small-amplitude period 2 pi sqrt(2 R / g) = "
            f"{2 * math.pi * math.sqrt(2 * b.radius / params.gravity):.3f} s")


def _set_metadata(motions: Sequence[GroundMotion]) -> dict[str, dict[str, Any]]:
    """Metadata rows by motion name for the motions that came from a record set (their ``source``)."""
    sets = {m.source[len(SOURCE_PREFIX):].partition(" ")[0] for m in motions if m.source.startswith(SOURCE_PREFIX)}
    out: dict[str, dict[str, Any]] = {}
    for name in sorted(sets & RECORD_SETS.keys()):
        for row in record_set_table(name).to_dict("records"):
            out[str(row["name"])] = row
    return out


def record_intensities(motions: Sequence[GroundMotion], params: PlatformParams, *,
                       damping: float = DAMPING) -> pd.DataFrame:
    """One row per motion: ``name``, ``pga_g``, ``pgv_m_s``, ``sa_g`` (at ``t_eff_s``), ``t_eff_s``,
    ``damping``, then, for a record-set motion, the columns of :func:`record_set_table`.

    The IMs are of the motions as given (100 %); a trial at ``scale`` % has ``scale / 100`` times them.

    Raises:
        MotionError: bad ``damping``; a record set's package missing.
    """
    import pandas as pd

    t_eff = isolator_period(params)
    meta = _set_metadata(motions)
    rows = []
    for m in motions:
        row: dict[str, Any] = {"name": m.name, "pga_g": pga_g(m), "pgv_m_s": pgv_m_s(m),
                               "sa_g": sa_g(m, t_eff, damping), "t_eff_s": t_eff, "damping": damping}
        if m.source.startswith(SOURCE_PREFIX):
            row.update({k: v for k, v in meta.get(m.name.removesuffix(NORMALISED_SUFFIX), {}).items()
                        if k not in row})
        rows.append(row)
    return pd.DataFrame(rows)
