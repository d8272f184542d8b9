"""The statistics of the fragility fits (``study.fragility``): the lognormal MLE with right-censoring,
the product-limit empirical fraction and the bootstrap over records; arrays in, numbers out.

The method, its decisions and references are in ``ris_twin/study/fragility.py``'s docstring and
docs/fragility.md; this module holds the numerics only (numpy and scipy), so the table-level code
stays short.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from scipy import optimize, special, stats

if TYPE_CHECKING:
    from numpy.typing import ArrayLike, NDArray

__all__ = ["MIN_UNCENSORED", "LognormalFit", "bootstrap_fits", "empirical_fragility", "fit_lognormal"]

MIN_UNCENSORED = 3
_LN_SQRT_2PI = 0.5 * math.log(2.0 * math.pi)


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
