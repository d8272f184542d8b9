"""Fragility curves from IDA capacities: lognormal maximum likelihood with right-censoring, bootstrap.

Input is the IDA search's ``capacities`` table, one row per (record, configuration, limit state):
``motion, n_cabinets, ecc_m, direction_deg, limit_state, capacity_scale, safe_scale, censored,
scale_max, resurrection, last_safe_scale, n_trials, pga_g, sa_g, t_eff_s``. A *configuration* is
(``n_cabinets``, ``ecc_m``, ``direction_deg``); its fragility for one limit state is the
distribution over records of the capacity IM_c, the lowest intensity at which the record brings the
platform to the state (the IDA way, Vamvatsikos & Cornell 2002), modelled as lognormal:

    P(state | IM = x) = Phi(ln(x / theta) / beta).

**Capacity = the bracket's upper end.** The search ends with a bracket (``safe_scale``,
``capacity_scale``] of width <= its tolerance (0.5 % of scale); ``capacity_scale`` is a tested scale
that did reach the state, ``safe_scale`` one that did not. The upper end is used because it is an
observed failure (the capacity is the lowest scale *observed* reaching the state, and the IM of an
observed failure is what a fragility fit takes); the true threshold lies inside the bracket, so each
ln IM_c is too high by at most ln(capacity/safe) ~ 0.5/80 = 0.6 % at an 80 % capacity - about half
that on average, against a dispersion beta ~ 0.3: theta is high by < 0.6 %, beta is unaffected.
``fragility_table`` reports the widest bracket of each configuration (``bracket_ln_max``). Non-monotone
records (``resurrection``: a scale above the capacity was safe again) keep their *first* crossing,
as the performance curves do (``curves.py``): a design must be safe at every lower intensity.
The IM of a trial is linear in scale: IM = scale/100 x the record's IM at 100 % (``pga_g``, ``sa_g``;
``im="scale"`` is the scale itself, %).

**Fit.** Without censoring the MLE is closed form: ln theta = mean(ln IM_c), beta^2 = mean((ln IM_c -
ln theta)^2) with 1/n (the MLE; ``beta_unbiased`` uses 1/(n-1), a factor sqrt(n/(n-1)): 1.012 for
44 records, 1.054 for 10). Records that never reached the state up to the search ceiling
x_max = scale_max/100 x IM are right-censored: each contributes 1 - Phi(ln(x_max/theta)/beta) and the
likelihood is maximised numerically (``scipy.optimize.minimize``, trust-exact, analytic gradient and
Hessian in (ln theta, ln beta)). Standard errors are the inverse observed information (closed form:
se(ln theta) = beta/sqrt(n), se(beta) = beta/sqrt(2n)). Fewer than ``MIN_UNCENSORED`` = 3 uncensored
records, or identical capacities, give ``ok = False`` and NaN parameters, never an exception.

**Empirical fraction.** The product-limit (Kaplan-Meier) estimate of P(IM_c <= x): a censored record
counts as not failed up to its ceiling and leaves the risk set above it, without being counted failed.
Where no record is censored below x (always below a common ceiling) it equals the plain fraction of
records with IM_c <= x. Beyond the largest observation, if that one is censored, it is NaN (unknown).

**Bootstrap.** Records are resampled with replacement (``boot`` = 1000 times, seeded), each resample
refitted; percentile intervals (``level`` = 90 %: 5-95 %) of theta, beta and, pointwise, of the curve.
Resamples whose fit is not ``ok`` are dropped (``n_boot`` counts those kept). The generator is seeded by
``seed`` and the configuration (not the limit state, nor the other configurations of the study), so
all states of a configuration resample the same records.

References:
    J. W. Baker (2015), Efficient analytical fragility function fitting using dynamic structural
    analysis, Earthquake Spectra 31(1), 579-599 (IDA and MLE fits, censoring of non-collapses).
    D. Vamvatsikos and C. A. Cornell (2002), Incremental dynamic analysis, Earthquake Engineering and
    Structural Dynamics 31(3), 491-514.
    E. L. Kaplan and P. Meier (1958), Nonparametric estimation from incomplete observations, JASA 53.
"""
from __future__ import annotations

import logging
import math
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd
from scipy import optimize, special, stats

from ris_twin.study.errors import StudyError

if TYPE_CHECKING:
    from collections.abc import Iterable, Sequence

    from numpy.typing import ArrayLike, NDArray

__all__ = ["IMS", "IM_UNITS", "LIMIT_STATES", "GROUP_COLUMNS", "TABLE_COLUMNS", "CURVE_COLUMNS",
           "PERFORMANCE_COLUMNS", "MIN_UNCENSORED", "LognormalFit", "capacity_im", "ceiling_im",
           "fit_lognormal", "empirical_fragility", "bootstrap_fits", "fragility_table", "fragility_curves",
           "performance_summary", "write_fragility"]

log = logging.getLogger(__name__)

IMS = ("scale", "pga_g", "sa_g")
IM_UNITS = {"scale": "%", "pga_g": "g", "sa_g": "g"}
LIMIT_STATES = ("impact", "a>0.25g", "a>0.30g", "a>0.33g")
CONFIG = ["n_cabinets", "ecc_m", "direction_deg"]
GROUP_COLUMNS = [*CONFIG, "limit_state"]
MIN_UNCENSORED = 3
TABLE_COLUMNS = ["im", *GROUP_COLUMNS, "n_records", "n_censored", "n_resurrection", "theta", "beta",
                 "beta_unbiased", "se_ln_theta", "se_beta", "theta_lo", "theta_hi", "beta_lo", "beta_hi",
                 "n_boot", "median_emp", "ceiling_max", "bracket_ln_max", "ok", "flag"]
CURVE_COLUMNS = ["im", *GROUP_COLUMNS, "x", "p", "p_lo", "p_hi", "p_emp", "n_observed"]
PERFORMANCE_COLUMNS = [*CONFIG, "n_records", "n_censored", "safe_p16", "safe_median", "safe_p84",
                       "median_bound", "p84_bound"]
_LN_SQRT_2PI = 0.5 * math.log(2.0 * math.pi)
_NEED = ["motion", *GROUP_COLUMNS, "capacity_scale", "censored", "scale_max"]


@dataclass(frozen=True, slots=True)
class LognormalFit:
    """A lognormal fragility fit. ``theta`` in the IM's unit; NaN everywhere when not ``ok``.

    ``flag`` says why a fit is not ok (``few_uncensored``, ``zero_dispersion``, ``no_convergence``) or
    warns about an ok one (``extrapolated``: theta above every censored record's ceiling).
    """

    theta: float
    beta: float
    se_ln_theta: float
    se_beta: float
    n: int
    n_censored: int
    ok: bool
    flag: str = ""

    def p(self, x: ArrayLike) -> NDArray[np.float64]:
        """P(state | IM = x), shape of ``x``; 0 at x = 0."""
        xa = np.asarray(x, dtype=float)
        with np.errstate(divide="ignore"):
            return np.asarray(stats.norm.cdf(np.log(xa / self.theta) / self.beta), dtype=float)


def _check(capacities: pd.DataFrame, im: str) -> None:
    if im not in IMS:
        raise StudyError("im", im, f"must be one of {list(IMS)}")
    missing = sorted(set(_NEED + ([] if im == "scale" else [im])) - set(capacities.columns))
    if missing:
        raise StudyError("capacities", missing, "missing columns for the fragility")
    cens = capacities["censored"].astype(bool).to_numpy()
    cap = capacities["capacity_scale"].to_numpy(dtype=float)
    bad = ~cens & ~(np.isfinite(cap) & (cap > 0))
    if bad.any():
        raise StudyError("capacities.capacity_scale", float(cap[bad][0]),
                         "must be finite and > 0 where not censored", str(capacities["motion"].to_numpy()[bad][0]))
    smax = capacities["scale_max"].to_numpy(dtype=float)
    if (cens & ~(np.isfinite(smax) & (smax > 0))).any():
        raise StudyError("capacities.scale_max", float(smax[cens & ~(smax > 0)][0]), "must be > 0 where censored")
    if im != "scale":
        v = capacities[im].to_numpy(dtype=float)
        if not (np.isfinite(v) & (v > 0)).all():
            raise StudyError(f"capacities.{im}", float(v[~(np.isfinite(v) & (v > 0))][0]), "must be finite and > 0")
    dup = capacities.duplicated(["motion", *GROUP_COLUMNS])
    if dup.any():
        raise StudyError("capacities", capacities.loc[dup, ["motion", *GROUP_COLUMNS]].iloc[0].tolist(),
                         "one row per (motion, configuration, limit_state) expected")


def _im_factor(capacities: pd.DataFrame, im: str) -> NDArray[np.float64]:
    if im == "scale":
        return np.ones(len(capacities))
    return capacities[im].to_numpy(dtype=float) / 100.0


def capacity_im(capacities: pd.DataFrame, im: str) -> NDArray[np.float64]:
    """Each row's capacity as an IM: ``capacity_scale`` (the bracket's upper end, see the module), or
    ``capacity_scale / 100 x`` the record's ``pga_g`` / ``sa_g``.

    Returns:
        Shape (len(capacities),), % for ``scale``, g otherwise; NaN where ``censored``.

    Raises:
        StudyError: ``im`` unknown, a column missing, a non-positive capacity or IM, a duplicate row.
    """
    _check(capacities, im)
    cens = capacities["censored"].astype(bool).to_numpy()
    x = capacities["capacity_scale"].to_numpy(dtype=float) * _im_factor(capacities, im)
    return np.where(cens, np.nan, x)


def ceiling_im(capacities: pd.DataFrame, im: str) -> NDArray[np.float64]:
    """Each row's search ceiling as an IM (``scale_max`` converted as ``capacity_im``), shape (n,)."""
    _check(capacities, im)
    return capacities["scale_max"].to_numpy(dtype=float) * _im_factor(capacities, im)


def _nll(par: NDArray[np.float64], lu: NDArray[np.float64], lc: NDArray[np.float64]
         ) -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
    """Negative log-likelihood in (mu = ln theta, s = ln beta), its gradient and Hessian (constants dropped)."""
    mu, s = float(par[0]), float(par[1])
    b = math.exp(s)
    zu = (lu - mu) / b
    zc = (lc - mu) / b
    logsf = special.log_ndtr(-zc)
    h = np.exp(-0.5 * zc**2 - _LN_SQRT_2PI - logsf)  # hazard phi/(1-Phi)
    dh = h * (h - zc)
    nu = len(lu)
    f = nu * s + 0.5 * float(zu @ zu) - float(logsf.sum())
    g = np.array([-(zu.sum() + h.sum()) / b, nu - float(zu @ zu) - float(h @ zc)])
    h_mm = (nu + dh.sum()) / b**2
    h_ms = (2.0 * zu.sum() + h.sum() + float(dh @ zc)) / b
    h_ss = 2.0 * float(zu @ zu) + float(dh @ zc**2) + float(h @ zc)
    return f, g, np.array([[h_mm, h_ms], [h_ms, h_ss]])


def fit_lognormal(im_obs: ArrayLike, censored: ArrayLike | None = None) -> LognormalFit:
    """Lognormal fragility by maximum likelihood, right-censored records included.

    Args:
        im_obs: shape (n,), > 0: the capacity IM of each record, or its ceiling where censored.
        censored: shape (n,) bool, the record did not reach the state up to ``im_obs``; default none.

    Returns:
        The fit; ``ok = False`` with NaN parameters for fewer than 3 uncensored records, identical
        uncensored capacities or a failed optimisation.
    """
    x = np.asarray(im_obs, dtype=float)
    c = np.zeros(x.shape, dtype=bool) if censored is None else np.asarray(censored, dtype=bool)
    n, nc = len(x), int(c.sum())
    nan = math.nan

    def bad(flag: str) -> LognormalFit:
        return LognormalFit(nan, nan, nan, nan, n, nc, ok=False, flag=flag)

    lu, lc = np.log(x[~c]), np.log(x[c])
    if len(lu) < MIN_UNCENSORED:
        return bad("few_uncensored")
    if np.ptp(lu) <= 1e-12 * max(1.0, float(np.abs(lu).max())):
        return bad("zero_dispersion")
    mu, b = float(lu.mean()), float(lu.std())
    if nc:
        res = optimize.minimize(lambda p: _nll(p, lu, lc)[:2], np.array([mu, math.log(b)]), jac=True,
                                hess=lambda p: _nll(p, lu, lc)[2], method="trust-exact",
                                options={"gtol": 1e-6})
        converged = res.success or float(np.abs(res.jac).max()) < 1e-5 * n  # "bad approximation" at round-off
        if not converged or not np.all(np.isfinite(res.x)):
            return bad("no_convergence")
        mu, b = float(res.x[0]), math.exp(float(res.x[1]))
    try:
        cov = np.linalg.inv(_nll(np.array([mu, math.log(b)]), lu, lc)[2])
        se_mu, se_b = math.sqrt(cov[0, 0]), b * math.sqrt(cov[1, 1])
    except (np.linalg.LinAlgError, ValueError):
        se_mu = se_b = nan
    flag = "extrapolated" if nc and mu > float(lc.max()) else ""
    return LognormalFit(math.exp(mu), b, se_mu, se_b, n, nc, ok=True, flag=flag)


def empirical_fragility(im_obs: ArrayLike, censored: ArrayLike, x: ArrayLike
                        ) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Kaplan-Meier estimate of P(IM_c <= x) (see the module) and the records whose outcome at x is known.

    Args:
        im_obs: shape (n,): capacity IM, or the ceiling where ``censored``.
        censored: shape (n,) bool.
        x: shape (m,) IMs to evaluate at.

    Returns:
        ``p`` shape (m,) (NaN past the largest observation when that one is censored) and
        ``n_observed`` shape (m,): n minus the records censored below x.
    """
    obs = np.asarray(im_obs, dtype=float)
    cen = np.asarray(censored, dtype=bool)
    xs = np.asarray(x, dtype=float)
    t = np.unique(obs[~cen])
    d = np.array([np.count_nonzero(obs[~cen] == v) for v in t])
    at_risk = np.array([np.count_nonzero(obs >= v) for v in t])
    surv = np.cumprod(1.0 - d / at_risk) if len(t) else np.ones(0)
    k = np.searchsorted(t, xs, side="right")  # number of distinct failure IMs <= x
    p = np.zeros(xs.shape)
    if len(t):
        p = np.where(k > 0, 1.0 - surv[np.maximum(k - 1, 0)], 0.0)
    if cen.any() and ((~cen).sum() == 0 or obs[cen].max() >= obs[~cen].max()):
        p = np.where(xs > obs[cen].max(), np.nan, p)
    n_obs = len(obs) - np.searchsorted(np.sort(obs[cen]), xs, side="left")
    return p, n_obs.astype(np.int64)


def _newton_rows(ln: NDArray[np.float64], cen: NDArray[np.bool_], iters: int = 100) -> NDArray[np.float64]:
    """The censored MLE of every row at once (rows = resamples, shape (B, n)): damped Newton in
    (ln theta, ln beta) with the gradient and Hessian of ``_nll``, from the uncensored moments. Returns
    (B, 2) theta, beta; NaN rows where it did not converge. ``fit_lognormal`` (scipy) is its reference."""
    wu_all, wc_all = (~cen).astype(float), cen.astype(float)
    nu_all = wu_all.sum(axis=1)
    mu = (wu_all * ln).sum(axis=1) / nu_all
    s = 0.5 * np.log((wu_all * (ln - mu[:, None]) ** 2).sum(axis=1) / nu_all)

    def nll(rows: NDArray[np.intp], mu: NDArray[np.float64], s: NDArray[np.float64], full: bool
            ) -> tuple[NDArray[np.float64], ...]:
        wu, wc, nu, b = wu_all[rows], wc_all[rows], nu_all[rows], np.exp(s)[:, None]
        z = (ln[rows] - mu[:, None]) / b
        logsf = special.log_ndtr(-z)
        f = nu * s + 0.5 * (wu * z**2).sum(axis=1) - (wc * logsf).sum(axis=1)
        if not full:
            return (f,)
        h = wc * np.exp(-0.5 * z**2 - _LN_SQRT_2PI - logsf)
        dh, zu, z2 = h * (h - z), wu * z, wu * z**2
        g0 = -(zu.sum(axis=1) + h.sum(axis=1)) / b[:, 0]
        g1 = nu - z2.sum(axis=1) - (h * z).sum(axis=1)
        hmm = (nu + dh.sum(axis=1)) / b[:, 0] ** 2
        hms = (2.0 * zu.sum(axis=1) + h.sum(axis=1) + (dh * z).sum(axis=1)) / b[:, 0]
        hss = 2.0 * z2.sum(axis=1) + (dh * z**2).sum(axis=1) + (h * z).sum(axis=1)
        return f, g0, g1, hmm, hms, hss

    active = np.arange(len(ln))
    done = np.zeros(len(ln), dtype=bool)
    for _ in range(iters):
        if not len(active):
            break
        f, g0, g1, hmm, hms, hss = nll(active, mu[active], s[active], True)
        det = hmm * hss - hms**2
        newton = (det > 0) & (hmm > 0)
        with np.errstate(divide="ignore", invalid="ignore"):
            d_mu = np.where(newton, -(hss * g0 - hms * g1) / det, -g0 / np.maximum(np.abs(hmm), 1.0))
            d_s = np.where(newton, -(hmm * g1 - hms * g0) / det, -g1 / np.maximum(np.abs(hss), 1.0))
        step = np.ones(len(active))
        for _h in range(30):  # halve the step where it does not lower the function
            worse = ~(nll(active, mu[active] + step * d_mu, s[active] + step * d_s, False)[0] <= f) & (
                ~newton | (np.maximum(np.abs(d_mu), np.abs(d_s)) > 1e-6))  # not rounding noise at the optimum
            if not worse.any():
                break
            step = np.where(worse, 0.5 * step, step)
        mu[active] += step * d_mu
        s[active] += step * d_s
        fin = newton & (np.maximum(np.abs(d_mu), np.abs(d_s)) < 1e-9)
        done[active[fin]] = True
        active = active[~fin & np.isfinite(mu[active]) & np.isfinite(s[active])]
    out = np.column_stack([np.exp(mu), np.exp(s)])
    out[~done] = np.nan
    return out


def bootstrap_fits(im_obs: ArrayLike, censored: ArrayLike, boot: int, rng: np.random.Generator
                   ) -> NDArray[np.float64]:
    """Refit ``boot`` resamples of the records (drawn with replacement by ``rng``).

    Args:
        im_obs: shape (n,) capacity IM, or the ceiling where ``censored`` (shape (n,) bool).

    Returns:
        Shape (boot, 2): theta, beta; NaN rows for resamples whose fit is not ok (fewer than 3
        uncensored records, identical capacities, no convergence). Resamples without censoring use the
        closed form, the others a vectorised Newton iteration on the same likelihood.
    """
    obs = np.asarray(im_obs, dtype=float)
    cen = np.asarray(censored, dtype=bool)
    idx = rng.integers(0, len(obs), size=(boot, len(obs)))
    ln, cb = np.log(obs)[idx], cen[idx]
    nu = (~cb).sum(axis=1)
    lu = np.where(cb, np.nan, ln)
    with np.errstate(invalid="ignore"):
        spread = np.nanmax(lu, axis=1, initial=-np.inf) - np.nanmin(lu, axis=1, initial=np.inf)
    good = (nu >= MIN_UNCENSORED) & (spread > 1e-12 * np.maximum(1.0, np.abs(ln).max(axis=1)))
    out = np.full((boot, 2), np.nan)
    plain = good & ~cb.any(axis=1)
    out[plain] = np.column_stack([np.exp(ln[plain].mean(axis=1)), ln[plain].std(axis=1)])
    mixed = good & cb.any(axis=1)
    if mixed.any():
        out[mixed] = _newton_rows(ln[mixed], cb[mixed])
    return out


def _seed(seed: int, key: tuple[object, ...]) -> np.random.Generator:
    """One stream per configuration, shared by its limit states: they resample the same records (identical
    capacities give identical intervals, and a state implied by another stays implied in every resample)."""
    n, e, d = key[:3]
    text = f"{int(str(n))}|{float(str(e))!r}|{float(str(d))!r}"
    return np.random.default_rng([seed, zlib.crc32(text.encode())])


def _groups(capacities: pd.DataFrame, im: str) -> Iterable[tuple[tuple[object, ...], pd.DataFrame,
                                                                 NDArray[np.float64], NDArray[np.bool_]]]:
    _check(capacities, im)
    df = capacities.assign(_x=np.where(capacities["censored"].astype(bool), ceiling_im(capacities, im),
                                       capacities["capacity_scale"].to_numpy(dtype=float) * _im_factor(capacities, im)))
    order = {s: k for k, s in enumerate(LIMIT_STATES)}
    keys = sorted(df.groupby(GROUP_COLUMNS, sort=False).groups,
                  key=lambda k: (k[0], k[1], k[2], order.get(k[3], len(order)), str(k[3])))
    grouped = df.groupby(GROUP_COLUMNS, sort=False)
    for key in keys:
        g = grouped.get_group(key).sort_values("motion", kind="stable")
        yield key, g, g["_x"].to_numpy(dtype=float), g["censored"].to_numpy(dtype=bool)


def _group_result(im: str, key: tuple[object, ...], g: pd.DataFrame, x: NDArray[np.float64], c: NDArray[np.bool_],
                  grid: NDArray[np.float64], boot: int, seed: int, q: list[float]) -> tuple[dict[str, object], pd.DataFrame]:
    fit = fit_lognormal(x, c)
    bs = bootstrap_fits(x, c, boot, _seed(seed, key)) if boot and fit.ok else np.full((0, 2), np.nan)
    bs = bs[np.isfinite(bs[:, 0])]
    lo, hi = np.percentile(bs, q, axis=0) if len(bs) else np.full((2, 2), np.nan)
    t_fail = np.unique(x[~c])
    f_fail = empirical_fragility(x, c, t_fail)[0]
    reach = np.flatnonzero(f_fail >= 0.5)
    brk = np.zeros(0)
    if "safe_scale" in g.columns:
        with np.errstate(divide="ignore", invalid="ignore"):
            brk = np.log(g["capacity_scale"].to_numpy(dtype=float) / g["safe_scale"].to_numpy(dtype=float))[~c]
        brk = brk[np.isfinite(brk)]
    nu = len(x) - int(c.sum())
    row: dict[str, object] = dict(zip(["im", *GROUP_COLUMNS], (im, *key)))
    row.update(n_records=len(x), n_censored=int(c.sum()),
               n_resurrection=int(g["resurrection"].astype(bool).sum()) if "resurrection" in g.columns else 0,
               theta=fit.theta, beta=fit.beta,
               beta_unbiased=fit.beta * math.sqrt(nu / (nu - 1)) if fit.ok and not c.any() else math.nan,
               se_ln_theta=fit.se_ln_theta, se_beta=fit.se_beta, theta_lo=lo[0], theta_hi=hi[0], beta_lo=lo[1],
               beta_hi=hi[1], n_boot=len(bs), median_emp=float(t_fail[reach[0]]) if len(reach) else math.nan,
               ceiling_max=float(x[c].max()) if c.any() else math.nan,
               bracket_ln_max=float(brk.max()) if len(brk) else math.nan, ok=fit.ok, flag=fit.flag)
    band = np.full((2, len(grid)), np.nan)
    if len(bs):
        with np.errstate(divide="ignore"):
            band = np.percentile(special.ndtr(np.log(grid[None, :] / bs[:, :1]) / bs[:, 1:]), q, axis=0)
    p_emp, n_obs = empirical_fragility(x, c, grid)
    curve = pd.DataFrame({"im": im, **dict(zip(GROUP_COLUMNS, key)), "x": grid,
                          "p": fit.p(grid) if fit.ok else np.full(len(grid), np.nan), "p_lo": band[0],
                          "p_hi": band[1], "p_emp": p_emp, "n_observed": n_obs})
    return row, curve


def _analyse(capacities: pd.DataFrame, im: str, x_grid: ArrayLike | None, boot: int, seed: int,
             level: float) -> tuple[pd.DataFrame, pd.DataFrame]:
    if not 0.0 < level < 1.0:
        raise StudyError("level", level, "must be in (0, 1)")
    if boot < 0:
        raise StudyError("boot", boot, "must be >= 0")
    q = [50.0 * (1.0 - level), 50.0 * (1.0 + level)]
    groups = list(_groups(capacities, im))
    if x_grid is None:
        top = max((float(x.max()) for _k, _g, x, _c in groups), default=1.0)
        grid = np.linspace(0.0, 1.25 * top, 126)
    else:
        grid = np.asarray(x_grid, dtype=float)
    results = [_group_result(im, key, g, x, c, grid, boot, seed, q) for key, g, x, c in groups]
    table = pd.DataFrame([r for r, _c in results], columns=TABLE_COLUMNS)
    curves = (pd.concat([c for _r, c in results], ignore_index=True) if results
              else pd.DataFrame(columns=CURVE_COLUMNS))
    return table, curves[CURVE_COLUMNS]


def fragility_table(capacities: pd.DataFrame, im: str, *, boot: int = 1000, seed: int = 0,
                    level: float = 0.90) -> pd.DataFrame:
    """One row per (n_cabinets, ecc_m, direction_deg, limit_state): the fit, its bootstrap interval and
    diagnostics (``TABLE_COLUMNS``; theta, its interval, ``median_emp`` and ``ceiling_max`` in the IM's unit).

    Raises:
        StudyError: as ``capacity_im``; ``level`` outside (0, 1); ``boot`` < 0.
    """
    return _analyse(capacities, im, None, boot, seed, level)[0]


def fragility_curves(capacities: pd.DataFrame, im: str, x_grid: ArrayLike | None = None, *, boot: int = 1000,
                     seed: int = 0, level: float = 0.90) -> pd.DataFrame:
    """Long table (``CURVE_COLUMNS``): per configuration and limit state, at each ``x`` of ``x_grid``
    (shape (m,), the IM's unit; default 126 points from 0 to 1.25 x the largest observation) the
    fitted ``p``, the pointwise bootstrap band ``p_lo``/``p_hi``, ``p_emp`` and ``n_observed``. The same
    seed gives the same resamples as ``fragility_table``."""
    return _analyse(capacities, im, x_grid, boot, seed, level)[1]


def performance_summary(capacities: pd.DataFrame, limit_state: str = "impact") -> pd.DataFrame:
    """The thesis-style performance curve over records: per configuration, quantiles (16/50/84 %) of each
    record's largest scale without the state (``safe_scale``; ``scale_max`` where censored, a lower bound).

    Returns:
        ``PERFORMANCE_COLUMNS``, scales in %; ``median_bound`` / ``p84_bound`` are True where a censored
        record's ceiling enters the quantile's interpolation (it is then a lower bound).

    Raises:
        StudyError: a column is missing or no row has ``limit_state``.
    """
    missing = sorted({*CONFIG, "limit_state", "safe_scale", "censored", "scale_max"} - set(capacities.columns))
    if missing:
        raise StudyError("capacities", missing, "missing columns for performance_summary")
    sel = capacities[capacities["limit_state"] == limit_state]
    if sel.empty:
        raise StudyError("limit_state", limit_state, "no row of capacities has this limit state")
    rows = []
    for key, g in sel.groupby(CONFIG, sort=True):
        cen = g["censored"].astype(bool).to_numpy()
        safe = np.where(cen, g["scale_max"].to_numpy(dtype=float), g["safe_scale"].to_numpy(dtype=float))
        p16, p50, p84 = np.quantile(safe, [0.16, 0.5, 0.84])
        cs = cen[np.argsort(safe, kind="stable")]

        def bound(q: float, cs: NDArray[np.bool_] = cs) -> bool:  # a censored value enters the interpolation
            h = (len(cs) - 1) * q
            return bool(cs[math.floor(h)] or cs[math.ceil(h)])

        rows.append(dict(zip(CONFIG, key), n_records=len(g), n_censored=int(cen.sum()), safe_p16=p16,
                         safe_median=p50, safe_p84=p84, median_bound=bound(0.5), p84_bound=bound(0.84)))
    return pd.DataFrame(rows, columns=PERFORMANCE_COLUMNS)


def write_fragility(capacities: pd.DataFrame, out_dir: Path, ims: Sequence[str] = IMS, *, boot: int = 1000,
                    seed: int = 0, level: float = 0.90) -> list[Path]:
    """Write ``fragility.csv``/``.parquet`` (the tables of every IM, stacked) and ``fragility_curves.csv``/
    ``.parquet`` (the curves, each IM on its default grid) into ``out_dir``; returns the four paths."""
    out_dir.mkdir(parents=True, exist_ok=True)
    parts = [_analyse(capacities, im, None, boot, seed, level) for im in ims]
    table = pd.concat([t for t, _c in parts], ignore_index=True)
    curves = pd.concat([c for _t, c in parts], ignore_index=True)
    paths = []
    for name, df in (("fragility", table), ("fragility_curves", curves)):
        for ext in ("csv", "parquet"):
            p = out_dir / f"{name}.{ext}"
            df.to_csv(p, index=False) if ext == "csv" else df.to_parquet(p, index=False)
            paths.append(p)
    log.info("wrote the fragility of %d configurations x limit states (%s) to %s", len(parts[0][0]) if parts else 0,
             ", ".join(ims), out_dir)
    return paths
