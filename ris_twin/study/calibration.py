"""Free-response calibration of the bowl and damping (thesis Ch. 5.4) by least squares on the response.

The thesis tuned s (period), R (small-amplitude acceleration-displacement) and c (peaks and decay)
by hand against the 15 cm / 75 cm/s pulse tests. Here the three are fitted together:
``scipy.optimize.least_squares`` minimises the difference between the measured platform
displacement relative to the table (along the loading direction) and the model's, the model being
driven by the table acceleration of the same record (a given ``ag`` column, or the table
displacement ``d`` low-passed zero-phase and differentiated twice).

Parameters: cone slope s, central radius R, exterior damping c (N s/m); interior bearings get
``interior_factor x c`` (eq 5.5's 2.5; N = 1 has no interior bearings). The sphere-cone transition
is kept slope-continuous, ``r* = s R / sqrt(1 + s^2)`` (eq 5.4: 0.095, 12.7 cm -> 1.201 cm).

Identifiability: R acts only where the balls are inside r* (bearing displacement below 2 r*,
about 2.4 cm). A record whose decay never gets there carries no information on R; then the
covariance reports a huge sigma_R and ``CalibrationResult.r_identified`` is False.

Elastomer-lined (damped) dishes, ``model="rolling"`` (docs/damping.md): the fitted parameters are
cone slope s, rolling-resistance coefficient mu_r and exterior viscous c (interior 2 c: both damping
terms scale with the ball's load); R, the load exponent and v_reg are kept from ``base``.
:func:`fit_table_3_1` fits (s, mu_r, load exponent, c) to the periods and damping ratios of
Table 3.1 (n = 0.5 log decrement of simulated pulse tests) instead of to a record.

Uncertainty: ``cov = s^2 (J^T J)^-1`` with ``s^2 = sum(res^2) / (m - 3)`` at the optimum. This
assumes independent residuals; sensor noise is white, so it is right for noise-dominated fits and
optimistic when model error dominates (residuals then correlate in time).
"""
from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares
from scipy.signal import butter, sosfiltfilt

from ris_twin.model import BowlParams, DampingParams, Excitation, PlatformParams, simulate
from ris_twin.motion import components, direction_vector
from ris_twin.study.errors import CalibrationError

__all__ = ["FreeResponseRecord", "CalibrationResult", "calibrate", "table_acceleration", "bowl_for",
           "calibrated_params", "rolling_params", "PARAM_NAMES", "ROLLING_PARAM_NAMES", "CALIBRATION_MODELS",
           "PulseTarget", "TABLE_3_1_DAMPED", "TableFit", "pulse_characteristics", "fit_table_3_1"]

log = logging.getLogger(__name__)
PARAM_NAMES = ("slope", "radius", "c_exterior")
_LO = np.array([0.005, 0.02, 0.0])
_HI = np.array([0.5, 5.0, 2.0e4])
ROLLING_PARAM_NAMES = ("slope", "mu_r", "c_exterior")
_LO_ROLL = np.array([0.005, 0.0, 0.0])
_HI_ROLL = np.array([0.5, 0.5, 2.0e4])
CALIBRATION_MODELS = ("viscous", "rolling")


@dataclass(frozen=True)
class FreeResponseRecord:
    """A pulse (free-response) test on a uniform time base.

    Attributes:
        t: (n,) times (s), uniform.
        d: (n,) table displacement along the loading direction (m).
        u: (n,) platform displacement relative to the table, same direction (m).
        ag: (n,) table acceleration (m/s^2) or None (then derived from ``d``).
        source: file it came from.
    """

    t: NDArray[np.float64]
    d: NDArray[np.float64]
    u: NDArray[np.float64]
    ag: NDArray[np.float64] | None = None
    source: str = ""

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=np.float64)
        if t.ndim != 1 or t.size < 100:
            raise CalibrationError("t", t.shape, "needs at least 100 samples", self.source)
        for name in ("d", "u", "ag"):
            v = getattr(self, name)
            if v is None:
                continue
            v = np.asarray(v, dtype=np.float64)
            if v.shape != t.shape:
                raise CalibrationError(name, v.shape, f"must have the shape of t {t.shape}", self.source)
            if not np.all(np.isfinite(v)):
                raise CalibrationError(name, "NaN/inf", "samples must be finite", self.source)
            object.__setattr__(self, name, v)
        from ris_twin.motion import check_uniform

        # the one time-base rule of every command (ris_twin.motion.timebase): steps within max(the printed
        # precision, 1e-3 dt) of the mean; here the values are binary (the CSV reader checks the text first)
        check_uniform(t, where="t", src=self.source, error=CalibrationError, instead="export it at the DAQ's fixed rate")
        dt = np.diff(t)
        if dt.mean() > 0.01:
            raise CalibrationError("t", f"dt = {dt.mean():g} s", "sampling must be 100 Hz or faster", self.source)
        object.__setattr__(self, "t", t)

    @property
    def dt(self) -> float:
        """Sample interval (s)."""
        return float((self.t[-1] - self.t[0]) / (self.t.size - 1))


def table_acceleration(d: NDArray[np.float64], dt: float, cutoff_hz: float = 20.0) -> NDArray[np.float64]:
    """Table acceleration from its displacement: zero-phase 4th-order Butterworth low-pass, then two
    central differences. (n,) m/s^2."""
    nyq = 0.5 / dt
    if not (0 < cutoff_hz < nyq):
        raise CalibrationError("--cutoff-hz", cutoff_hz, f"must be in (0, {nyq:g}) Hz (Nyquist)")
    sos = butter(4, cutoff_hz / nyq, output="sos")
    pad = max(3 * int(1.0 / (cutoff_hz * dt)), 30)
    ds = sosfiltfilt(sos, d - d[0], padtype="constant", padlen=min(pad, d.size - 1)) + d[0]
    return np.gradient(np.gradient(ds, dt), dt)


def bowl_for(base: BowlParams, slope: float, radius: float) -> BowlParams:
    """``base`` with s and R changed and r* = s R / sqrt(1 + s^2) (slope-continuous, eq 5.4)."""
    return BowlParams(radius=radius, r_star=slope * radius / math.sqrt(1.0 + slope * slope), slope=slope,
                      r_max=base.r_max, lip_slope=base.lip_slope)


def calibrated_params(base: PlatformParams, slope: float, radius: float, c_exterior: float,
                      interior_factor: float | None = None) -> PlatformParams:
    """``base`` with the fitted bowl and constant damping c (interior = factor x c)."""
    f = base.damping.interior_factor if interior_factor is None else interior_factor
    damp = DampingParams(model="constant", c_exterior=c_exterior, c_interior=f * c_exterior, interior_factor=f)
    return base.replace(bowl=bowl_for(base.bowl, slope, radius), damping=damp)


def rolling_params(base: PlatformParams, slope: float, mu_r: float, c_exterior: float,
                   load_exponent: float | None = None, anisotropy: float | None = None) -> PlatformParams:
    """``base`` with cone slope s (R kept, r* slope-continuous) and the ``rolling`` damping model:
    rolling resistance mu_r (load exponent, anisotropy and v_reg from ``base`` when it is a rolling
    model) plus viscous c (interior bearings 2 c, twice the load)."""
    d = base.damping if base.damping.model == "rolling" else DampingParams.for_model("rolling")
    a = d.load_exponent if load_exponent is None else load_exponent
    k = d.anisotropy if anisotropy is None else anisotropy
    damp = DampingParams(model="rolling", c_exterior=c_exterior, c_interior=2.0 * c_exterior, mu_r=mu_r,
                         load_exponent=a, load_ref=d.load_ref, v_reg=d.v_reg, anisotropy=k)
    return base.replace(bowl=bowl_for(base.bowl, slope, base.bowl.radius), damping=damp)


@dataclass(frozen=True)
class CalibrationResult:
    """A fit of (s, R, c) (``model="viscous"``) or (s, mu_r, c) (``model="rolling"``).

    Attributes:
        values: fitted (s, R (m), c (N s/m)).
        std: one-sigma uncertainties, same units.
        cov: (3, 3) covariance.
        residual_rms_m: RMS of the displacement residual (m).
        n_samples: residuals used.
        nfev: model runs.
        params: the calibrated platform.
        r_identified: the record reaches the spherical region (|u| < 2 r*) for at least 3 s.
        message: the optimiser's status message.
        model: ``viscous`` or ``rolling``; ``names`` the three fitted parameters.
    """

    values: tuple[float, float, float]
    std: tuple[float, float, float]
    cov: NDArray[np.float64]
    residual_rms_m: float
    n_samples: int
    nfev: int
    params: PlatformParams
    r_identified: bool
    message: str
    model: str = "viscous"

    @property
    def names(self) -> tuple[str, str, str]:
        """The fitted parameters' names."""
        return ROLLING_PARAM_NAMES if self.model == "rolling" else PARAM_NAMES

    def as_dict(self) -> dict[str, float]:
        """``{slope, radius, c_exterior, slope_std, ...}`` (``mu_r`` for ``radius`` when rolling)."""
        out = dict(zip(self.names, self.values))
        out.update({f"{k}_std": v for k, v in zip(self.names, self.std)})
        out["residual_rms_m"] = self.residual_rms_m
        return out


def calibrate(record: FreeResponseRecord, base: PlatformParams | None = None, *, direction_deg: float = 0.0,
              x0: tuple[float, float, float] | None = None, cutoff_hz: float = 20.0,
              model: str = "viscous") -> CalibrationResult:
    """Fit (s, R, c) to a free-response record; with ``model="rolling"`` (s, mu_r, c) (elastomer-lined dishes).

    Args:
        record: the pulse test.
        base: the platform (N, mass, eccentricity, r_max, lip, interior factor); default the thesis'.
        direction_deg: loading direction of the pulse (0 = front-to-back).
        x0: start (s, R, c) or (s, mu_r, c); default from ``base`` (its bowl and damping).
        cutoff_hz: low-pass of the table displacement before differentiating (if no ``ag``).
        model: ``viscous`` (the thesis' eq 5.5 form) or ``rolling`` (docs/damping.md).

    Raises:
        CalibrationError: bad start values or a failed optimisation.
    """
    from ris_twin.model import damping_coefficients

    base = base or PlatformParams()
    if model not in CALIBRATION_MODELS:
        raise CalibrationError("--model", model, f"must be one of {CALIBRATION_MODELS}")
    rolling = model == "rolling"
    lo, hi = (_LO_ROLL, _HI_ROLL) if rolling else (_LO, _HI)
    build = rolling_params if rolling else calibrated_params
    dt = record.dt
    ag = record.ag if record.ag is not None else table_acceleration(record.d, dt, cutoff_hz)
    exc = Excitation(dt, components(ag, direction_deg), t0=0.0)
    duration = (record.t.size - 1) * dt
    e = direction_vector(direction_deg)
    if x0 is None and rolling:
        d = base.damping if base.damping.model == "rolling" else DampingParams.for_model("rolling")
        x0 = (base.bowl.slope, d.mu_r or 0.05, float(damping_coefficients(base)[0]) or 100.0)
    elif x0 is None:
        x0 = (base.bowl.slope, base.bowl.radius, float(damping_coefficients(base)[0]) or 100.0)
    x0a = np.asarray(x0, dtype=np.float64)
    if not (np.all(x0a > lo) and np.all(x0a < hi)):
        raise CalibrationError("--x0", tuple(x0), f"must lie inside the bounds {lo.tolist()} .. {hi.tolist()}")
    ref = np.where(x0a > 0, x0a, 1.0)

    def model_u(x: NDArray[np.float64]) -> NDArray[np.float64]:
        p = build(base, float(x[0]), float(x[1]), float(x[2]))
        tr = simulate(p, exc, dt=dt, duration=duration)
        return tr.states[:, 0:2] @ e

    def resid(z: NDArray[np.float64]) -> NDArray[np.float64]:
        return model_u(z * ref) - record.u

    sol = least_squares(resid, x0a / ref, bounds=(lo / ref, hi / ref), x_scale=1.0, diff_step=1e-5,
                        xtol=1e-10, ftol=1e-10, gtol=1e-10, max_nfev=200)
    if sol.status <= 0:
        raise CalibrationError("fit", sol.message, "least squares did not converge", record.source)
    x = sol.x * ref
    m = sol.fun.size
    s2 = float(sol.fun @ sol.fun) / max(m - 3, 1)
    jx = sol.jac / ref[None, :]
    try:
        cov = s2 * np.linalg.inv(jx.T @ jx)
    except np.linalg.LinAlgError:
        cov = np.full((3, 3), np.inf)
    std = tuple(float(math.sqrt(v)) if v >= 0 else math.inf for v in np.diag(cov))
    p = build(base, *map(float, x))
    inside = np.abs(record.u) < 2.0 * p.bowl.r_star
    # the last 3 s must be (nearly) inside the spherical region for R to be seen (R is not fitted when rolling)
    tail = inside[-max(1, int(3.0 / dt)):]
    r_ok = (not rolling) and bool(tail.mean() > 0.9) and std[1] < 0.1 * x[1]
    log.info("calibration (%s): %.5g %.5g %.5g rms=%.3g m (%d runs)", model, *x, math.sqrt(s2), sol.nfev)
    return CalibrationResult((float(x[0]), float(x[1]), float(x[2])), std, cov,
                             float(np.sqrt(np.mean(sol.fun**2))), m, int(sol.nfev), p, r_ok, str(sol.message), model)


# ---------------------------------------------------------------------------------------------
# Table 3.1: the damped dishes' pulse-test periods and damping ratios (n = 0.5).

@dataclass(frozen=True)
class PulseTarget:
    """One pulse test of Table 3.1: N cabinets loaded in ``direction_deg``, measured T (s) and zeta."""

    n_cabinets: int
    direction_deg: float
    period_s: float
    damping_ratio: float
    label: str = ""


#: Table 3.1, damped dishes (first half cycle, n = 0.5): single and ganged (N = 2), front-to-back
#: (0 deg) and side-to-side (90 deg).
TABLE_3_1_DAMPED = (
    PulseTarget(1, 0.0, 1.60, 0.357, "single, front-to-back"),
    PulseTarget(1, 90.0, 1.80, 0.412, "single, side-to-side"),
    PulseTarget(2, 0.0, 1.60, 0.421, "ganged, front-to-back"),
    PulseTarget(2, 90.0, 1.62, 0.490, "ganged, side-to-side"),
)


def pulse_characteristics(params: PlatformParams, direction_deg: float, *, disp: float = 0.20, vel: float = 0.75,
                          duration: float = 12.0, cycles: float = 0.5, solver: str = "realtime"
                          ) -> tuple[float | None, float | None]:
    """(T, zeta) of a simulated pulse test, the way Table 3.1 was computed (eqs 3.1-3.2, ``cycles`` = n).

    The pulse is Ch. 3.2.2's abrupt table move (``disp`` at ``vel``; 20 cm is the damped dishes'
    plotted test); T and zeta come from the displacement along the loading direction after the
    pulse (``response.free_response``).
    """
    from ris_twin.model import free_response
    from ris_twin.motion import pulse

    m = pulse(disp=disp, vel=vel)
    exc = Excitation(m.dt, components(m.ag, direction_deg), t0=0.0)
    tr = simulate(params, exc, solver=solver, dt=1e-3, duration=duration)
    u = tr.states[:, 0:2] @ direction_vector(direction_deg)
    fr = free_response(tr.t, u, m.last_significant_time(), cycles=cycles)
    return fr.period_s, fr.damping_ratio


@dataclass(frozen=True)
class TableFit:
    """A fit of the rolling model to pulse targets.

    Attributes:
        values: (slope, mu_r, load_exponent, c_exterior (N s/m), anisotropy).
        rows: per target (target, model T (s), model zeta).
        params_single: the fitted N = 1 platform (base with the fitted bowl and damping).
        nfev: model evaluations (each = one pulse test per target).
    """

    values: tuple[float, float, float, float, float]
    rows: tuple[tuple[PulseTarget, float, float], ...]
    params_single: PlatformParams
    nfev: int


def fit_table_3_1(targets: tuple[PulseTarget, ...] = TABLE_3_1_DAMPED, base: PlatformParams | None = None, *,
                  x0: tuple[float, ...] = (0.07852, 0.06842, 0.5524, 472.2, 1.0), disp: float = 0.20,
                  period_tol: float = 0.10, zeta_tol: float = 0.03, period_slack: float = 0.07,
                  max_evals: int = 400) -> TableFit:
    """Fit (s, mu_r, load exponent, c[, anisotropy]) of the rolling model to the periods and damping ratios.

    A 4-value ``x0`` fits an isotropic liner (anisotropy 1); a 5-value one fits the anisotropy kappa
    too (``DampingParams.anisotropy``: the only parameter that makes the two loading directions
    differ, docs/damping.md). One parameter set for all targets (the same lined dishes under one or
    two cabinets). The
    objective is ``sum_k ((zeta_k - zeta*_k)/zeta_tol)^2 + max(0, |T_k/T*_k - 1| - period_slack)^2 / period_tol^2``:
    the damping ratios by least squares, the periods only once they stray more than ``period_slack``
    (the model's period is nearly the same in both directions, Table 3.1's is not, so a strict
    period fit would pull the damping away). Nelder-Mead (the n = 0.5 statistics jump by one
    sample as parameters move, a gradient method stalls on that). The default start is the isotropic
    fit (kappa = 1); from there the 400 evaluations (about 50 s) reach kappa = 1.183 and every damping
    ratio within 0.5 points; a start at kappa = 1.145 ends at 1.178 with the same residuals, so
    kappa is identified to about +-0.005.

    Raises:
        CalibrationError: a simulated pulse test yields no half cycle.
    """
    from scipy.optimize import minimize

    base = base or PlatformParams()
    if len(x0) not in (4, 5):
        raise CalibrationError("x0", tuple(x0), "must be (s, mu_r, load exponent, c) or those and the anisotropy")
    lo = np.array([0.05, 0.0, 0.0, 0.0, 0.25])[: len(x0)]
    hi = np.array([0.2, 0.4, 2.0, 2000.0, 4.0])[: len(x0)]

    def platform(x: NDArray[np.float64], n: int) -> PlatformParams:
        return rolling_params(base.replace(n_cabinets=n), float(x[0]), float(x[1]), float(x[3]),
                              load_exponent=float(x[2]), anisotropy=float(x[4]) if len(x) > 4 else 1.0)

    def evaluate(x: NDArray[np.float64]) -> list[tuple[float, float]]:
        out = []
        for tg in targets:
            T, z = pulse_characteristics(platform(x, tg.n_cabinets), tg.direction_deg, disp=disp)
            if T is None or z is None:
                raise CalibrationError("fit", tuple(x), f"the pulse test '{tg.label}' has no half cycle")
            out.append((T, z))
        return out

    def objective(x: NDArray[np.float64]) -> float:
        if np.any(x < lo) or np.any(x > hi):
            return 1e6
        tot = 0.0
        for tg, (T, z) in zip(targets, evaluate(x)):
            tot += (max(0.0, abs(T / tg.period_s - 1.0) - period_slack) / period_tol) ** 2
            tot += ((z - tg.damping_ratio) / zeta_tol) ** 2
        return tot

    sol = minimize(objective, np.asarray(x0, dtype=np.float64), method="Nelder-Mead",
                   options={"xatol": 1e-5, "fatol": 1e-6, "maxfev": max_evals})
    x = sol.x
    rows = tuple((tg, T, z) for tg, (T, z) in zip(targets, evaluate(x)))
    kappa = float(x[4]) if len(x) > 4 else 1.0
    return TableFit((float(x[0]), float(x[1]), float(x[2]), float(x[3]), kappa), rows, platform(x, 1), int(sol.nfev))
