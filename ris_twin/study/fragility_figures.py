"""Figures of the fragility study (``fragility.py``): fragility curves per N and e, and the thesis-style
performance curve beside the fragility medians.

Per direction and IM:

* ``fragility_<im>_<direction>_impact.png``: one panel per N, P(impact | IM) with one colour per
  eccentricity: the fitted lognormal (line), its pointwise bootstrap band (shaded) and the empirical
  (Kaplan-Meier) fraction at each record's capacity (steps and dots).
* ``fragility_<im>_<direction>_accel.png``: the same for the acceleration limit states of Ch. 5.5.2
  (a row per state: a_max > 0.25 / 0.30 / 0.33 g, or impact - the thesis' colour code).
* ``fragility_<im>_<direction>_vs_performance.png``: (a) the thesis-style performance curve (Fig 5.11 b)
  from the IDA - median over records of the largest scale without impact vs e, a line per N, the
  16-84 % range as error bars - and (b) the impact fragility median theta vs e, a line per N, with its
  bootstrap interval. With ``im="scale"`` both panels are in % of the record and share the axis.

matplotlib (Agg) is imported only when a figure is drawn, as in ``figures.py``.
"""
from __future__ import annotations

import logging
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from ris_twin.study.errors import StudyError
from ris_twin.study.figures import direction_label
from ris_twin.study.fragility import IMS, empirical_fragility, fragility_curves, performance_summary

if TYPE_CHECKING:
    from collections.abc import Sequence
    from pathlib import Path

__all__ = ["IM_LABELS", "fragility_figure", "comparison_figure", "write_fragility_figures"]

log = logging.getLogger(__name__)
IM_LABELS = {"scale": "ground motion scaling (% of the record)", "pga_g": "PGA (g)",
             "sa_g": "Sa(T_eff) (g)"}
_IM_SHORT = {"scale": "GM scaling (%)", "pga_g": "PGA (g)", "sa_g": "Sa(T_eff) (g)"}
_STATE_LABELS = {"impact": "impact", "a>0.25g": "a_max > 0.25 g or impact", "a>0.30g": "a_max > 0.30 g or impact",
                 "a>0.33g": "a_max > 0.33 g or impact"}
_STYLES = ["-", "--", "-.", ":", (0, (5, 1)), (0, (3, 1, 1, 1))]


def _plt():  # type: ignore[no-untyped-def]
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _finish(plt, fig, path: Path, title: str) -> Path:  # type: ignore[no-untyped-def]
    """Title, layout, save (110 dpi) and close ``fig``; returns ``path``."""
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _colours(n: int) -> list[tuple[float, float, float, float]]:
    import matplotlib

    cmap = matplotlib.colormaps["viridis"]
    return [cmap(v) for v in np.linspace(0.0, 0.85, max(n, 1))]


def fragility_figure(capacities: pd.DataFrame, curves: pd.DataFrame, im: str, direction: float,
                     states: Sequence[str], path: Path, title: str = "") -> Path:
    """Rows = ``states``, columns = N: P(state | IM) per eccentricity (fit, band, empirical steps).

    Args:
        capacities: the IDA capacities (the empirical steps are drawn at the records' capacities).
        curves: ``fragility_curves(capacities, im)`` (columns ``CURVE_COLUMNS``).
        im: ``scale``, ``pga_g`` or ``sa_g`` (the x axis).
        direction: ``direction_deg`` to draw.
        states: the limit states, one row of panels each.
        path: the PNG to write.
    """
    plt = _plt()
    cv = curves[(curves["im"] == im) & (curves["direction_deg"] == direction)]
    ns = sorted(cv["n_cabinets"].unique())
    eccs = sorted(cv["ecc_m"].unique())
    cols = _colours(len(eccs))
    fig, axes = plt.subplots(len(states), len(ns), figsize=(3.1 * len(ns) + 0.6, 2.8 * len(states) + 0.7),
                             sharex=True, sharey=True, squeeze=False)
    sel = capacities[capacities["direction_deg"] == direction]
    for r, state in enumerate(states):
        for k, n in enumerate(ns):
            ax = axes[r, k]
            for e, col in zip(eccs, cols):
                g = cv[(cv["n_cabinets"] == n) & (cv["ecc_m"] == e) & (cv["limit_state"] == state)]
                if g.empty:
                    continue
                ax.fill_between(g["x"], g["p_lo"], g["p_hi"], color=col, alpha=0.18, lw=0)
                ax.plot(g["x"], g["p"], color=col, lw=1.3, label=f"e = {e * 100:g} cm")
                rec = sel[(sel["n_cabinets"] == n) & (sel["ecc_m"] == e) & (sel["limit_state"] == state)]
                cen = rec["censored"].astype(bool).to_numpy()
                fac = np.ones(len(rec)) if im == "scale" else rec[im].to_numpy(dtype=float) / 100.0
                obs = np.where(cen, rec["scale_max"].to_numpy(dtype=float), rec["capacity_scale"].to_numpy(dtype=float)) * fac
                t = np.unique(obs[~cen])
                if len(t):
                    p = empirical_fragility(obs, cen, t)[0]
                    ax.step(np.r_[0.0, t], np.r_[0.0, p], where="post", color=col, lw=0.6, alpha=0.8)
                    ax.plot(t, p, "o", ms=2.5, color=col, alpha=0.9)
            ax.set_ylim(-0.02, 1.02)
            ax.set_xlim(left=0.0)
            ax.grid(alpha=0.3)
            if r == 0:
                ax.set_title(f"N = {n}", fontsize=9)
            if k == 0:
                ax.set_ylabel(f"P({_STATE_LABELS.get(state, state)})", fontsize=8)
            if r == len(states) - 1:
                ax.set_xlabel(IM_LABELS[im], fontsize=8)
    axes[0, 0].legend(fontsize=7, loc="lower right")
    return _finish(plt, fig, path, title or f"fragility, {direction_label(direction)} (line: lognormal MLE, "
                   "band: 90 % bootstrap, steps: records)")


def comparison_figure(capacities: pd.DataFrame, table: pd.DataFrame, im: str, direction: float, path: Path,
                      title: str = "") -> Path:
    """(a) median (16-84 %) over records of the largest scale without impact vs e per N; (b) the impact
    fragility median theta vs e per N with its bootstrap interval (``table``: ``fragility_table``)."""
    plt = _plt()
    perf = performance_summary(capacities[capacities["direction_deg"] == direction])
    tab = table[(table["im"] == im) & (table["direction_deg"] == direction) & (table["limit_state"] == "impact")]
    fig, (a, b) = plt.subplots(1, 2, figsize=(10.5, 4.3), sharey=im == "scale")
    ns = sorted(perf["n_cabinets"].unique())
    span = float(np.ptp(perf["ecc_m"])) * 100 or 1.0
    for k, n in enumerate(ns):
        dx = (k - (len(ns) - 1) / 2) * 0.012 * span  # side by side, so the bars do not hide each other
        ls = _STYLES[k % len(_STYLES)]
        g = perf[perf["n_cabinets"] == n].sort_values("ecc_m")
        e = g["ecc_m"].to_numpy() * 100 + dx
        a.errorbar(e, g["safe_median"], yerr=[g["safe_median"] - g["safe_p16"], g["safe_p84"] - g["safe_median"]],
                   marker="s", ms=4, ls=ls, capsize=2.5, lw=1.1, label=f"N = {n}")
        bound = g["median_bound"].to_numpy(dtype=bool)
        if bound.any():
            a.plot(e[bound], g["safe_median"].to_numpy()[bound], "^", ms=8, mfc="none", color="black")
        t = tab[tab["n_cabinets"] == n].sort_values("ecc_m")
        t = t[t["ok"].astype(bool)]
        et = t["ecc_m"].to_numpy() * 100 + dx
        b.errorbar(et, t["theta"], yerr=[t["theta"] - t["theta_lo"], t["theta_hi"] - t["theta"]], marker="o",
                   ms=4, ls=ls, capsize=2.5, lw=1.1, label=f"N = {n}")
    a.set_ylabel("largest GM scaling without impact (%)\nmedian over records, 16-84 %")
    b.set_ylabel(f"impact fragility median theta, {_IM_SHORT[im]}\nwith its 90 % bootstrap interval")
    for ax, letter in ((a, "a"), (b, "b")):
        ax.set_xlabel("eccentricity e (cm)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        ax.set_title(f"({letter})", loc="left", fontsize=9)
    if im == "scale":
        b.yaxis.set_tick_params(labelleft=True)
    return _finish(plt, fig, path, title or f"performance curve over records vs fragility median, "
                   f"{direction_label(direction)}\n(open triangle: the median is a lower bound, censored records)")


def write_fragility_figures(capacities: pd.DataFrame, table: pd.DataFrame, out_dir: Path, im: str, *,
                            curves: pd.DataFrame | None = None, boot: int = 1000, seed: int = 0) -> list[Path]:
    """All fragility figures of one IM into ``out_dir`` (names in the module docstring).

    Args:
        capacities: the IDA capacities.
        table: ``fragility_table(capacities, im)`` or ``fragility.parquet`` (its rows of ``im`` are used).
        out_dir: folder (created).
        im: ``scale``, ``pga_g`` or ``sa_g``.
        curves: ``fragility_curves(capacities, im)`` if already computed; else computed here with
            ``boot`` and ``seed`` (pass those of the table, so the bands match its intervals).

    Raises:
        StudyError: ``im`` unknown or ``table`` has no row of it.
    """
    if im not in IMS:
        raise StudyError("im", im, f"must be one of {list(IMS)}")
    if table.empty or not (table["im"] == im).any():
        raise StudyError("table.im", im, "the fragility table has no row of this IM")
    out_dir.mkdir(parents=True, exist_ok=True)
    cv = fragility_curves(capacities, im, boot=boot, seed=seed) if curves is None else curves
    present = list(dict.fromkeys(capacities["limit_state"]))
    accel = [s for s in ("a>0.25g", "a>0.30g", "a>0.33g") if s in present] + [
        s for s in present if s != "impact" and s not in _STATE_LABELS]
    out: list[Path] = []
    for d in sorted(capacities["direction_deg"].unique()):
        lab = direction_label(d)
        if "impact" in present:
            out.append(fragility_figure(capacities, cv, im, d, ["impact"], out_dir / f"fragility_{im}_{lab}_impact.png",
                                        f"P(impact | {IM_LABELS[im]}), {lab} (line: lognormal MLE, band: 90 % "
                                        "bootstrap, steps: records)"))
            out.append(comparison_figure(capacities, table, im, d, out_dir / f"fragility_{im}_{lab}_vs_performance.png"))
        if accel:
            out.append(fragility_figure(capacities, cv, im, d, accel, out_dir / f"fragility_{im}_{lab}_accel.png",
                                        f"P(acceleration limit state | {IM_LABELS[im]}), {lab}"))
    log.info("wrote %d fragility figures (%s) to %s", len(out), im, out_dir)
    return out
