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
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd
from scipy import special

from ris_twin.study._lognormal import (MIN_UNCENSORED, LognormalFit, bootstrap_fits, empirical_fragility,
                                       fit_lognormal)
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
TABLE_COLUMNS = ["im", *GROUP_COLUMNS, "n_records", "n_censored", "n_resurrection", "theta", "beta",
                 "beta_unbiased", "se_ln_theta", "se_beta", "theta_lo", "theta_hi", "beta_lo", "beta_hi",
                 "n_boot", "median_emp", "ceiling_max", "bracket_ln_max", "ok", "flag"]
CURVE_COLUMNS = ["im", *GROUP_COLUMNS, "x", "p", "p_lo", "p_hi", "p_emp", "n_observed"]
PERFORMANCE_COLUMNS = [*CONFIG, "n_records", "n_censored", "safe_p16", "safe_median", "safe_p84",
                       "median_bound", "p84_bound"]
_NEED = ["motion", *GROUP_COLUMNS, "capacity_scale", "censored", "scale_max"]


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
