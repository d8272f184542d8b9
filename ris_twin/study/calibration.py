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
           "calibrated_params", "PARAM_NAMES"]

log = logging.getLogger(__name__)
PARAM_NAMES = ("slope", "radius", "c_exterior")
_LO = np.array([0.005, 0.02, 0.0])
_HI = np.array([0.5, 5.0, 2.0e4])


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
        dt = np.diff(t)
        if not (dt.min() > 0 and np.ptp(dt) <= 1e-6 * dt.mean() + 1e-12):
            raise CalibrationError("t", f"dt in [{dt.min():g}, {dt.max():g}]", "must be uniform and increasing",
                                   self.source)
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


@dataclass(frozen=True)
class CalibrationResult:
    """A fit of (s, R, c).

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

    def as_dict(self) -> dict[str, float]:
        """``{slope, radius, c_exterior, slope_std, ...}``."""
        out = dict(zip(PARAM_NAMES, self.values))
        out.update({f"{k}_std": v for k, v in zip(PARAM_NAMES, self.std)})
        out["residual_rms_m"] = self.residual_rms_m
        return out


def calibrate(record: FreeResponseRecord, base: PlatformParams | None = None, *, direction_deg: float = 0.0,
              x0: tuple[float, float, float] | None = None, cutoff_hz: float = 20.0) -> CalibrationResult:
    """Fit (s, R, c) to a free-response record.

    Args:
        record: the pulse test.
        base: the platform (N, mass, eccentricity, r_max, lip, interior factor); default the thesis'.
        direction_deg: loading direction of the pulse (0 = front-to-back).
        x0: start (s, R, c); default from ``base`` (its bowl and exterior damping coefficient).
        cutoff_hz: low-pass of the table displacement before differentiating (if no ``ag``).

    Raises:
        CalibrationError: bad start values or a failed optimisation.
    """
    from ris_twin.model import damping_coefficients

    base = base or PlatformParams()
    dt = record.dt
    ag = record.ag if record.ag is not None else table_acceleration(record.d, dt, cutoff_hz)
    exc = Excitation(dt, components(ag, direction_deg), t0=0.0)
    duration = (record.t.size - 1) * dt
    e = direction_vector(direction_deg)
    if x0 is None:
        x0 = (base.bowl.slope, base.bowl.radius, float(damping_coefficients(base)[0]) or 100.0)
    x0a = np.asarray(x0, dtype=np.float64)
    if not (np.all(x0a > _LO) and np.all(x0a < _HI)):
        raise CalibrationError("--x0", tuple(x0), f"must lie inside the bounds {_LO.tolist()} .. {_HI.tolist()}")
    ref = np.where(x0a > 0, x0a, 1.0)

    def model_u(x: NDArray[np.float64]) -> NDArray[np.float64]:
        p = calibrated_params(base, float(x[0]), float(x[1]), float(x[2]))
        tr = simulate(p, exc, dt=dt, duration=duration)
        return tr.states[:, 0:2] @ e

    def resid(z: NDArray[np.float64]) -> NDArray[np.float64]:
        return model_u(z * ref) - record.u

    sol = least_squares(resid, x0a / ref, bounds=(_LO / ref, _HI / ref), x_scale=1.0, diff_step=1e-5,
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
    p = calibrated_params(base, *map(float, x))
    inside = np.abs(record.u) < 2.0 * p.bowl.r_star
    # the last 3 s must be (nearly) inside the spherical region for R to be seen
    tail = inside[-max(1, int(3.0 / dt)):]
    r_ok = bool(tail.mean() > 0.9) and std[1] < 0.1 * x[1]
    log.info("calibration: s=%.5f R=%.5f c=%.2f rms=%.3g m (%d runs)", *x, math.sqrt(s2), sol.nfev)
    return CalibrationResult((float(x[0]), float(x[1]), float(x[2])), std, cov,
                             float(np.sqrt(np.mean(sol.fun**2))), m, int(sol.nfev), p, r_ok, str(sol.message))
