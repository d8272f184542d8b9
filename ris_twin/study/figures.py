"""Figures of the sweep: peak responses vs scaling (thesis Figs 5.7-5.10) and Fig 5.11 curves.

Markers follow the thesis' colour code: red = impact (d_max >= 18 cm or a ball past the lip of its
lower or upper bowl), yellow = a_max > 0.3 g, white = operational. a_max is eq 5.6-5.7 at the
cabinet centroids, as the thesis plots it (``a_max_g``; the mass-centre value ``a_max_cg_g`` is in
the results, not plotted).
"""
from __future__ import annotations

import logging
import math
from pathlib import Path

import pandas as pd

__all__ = ["write_figures", "peak_figure", "curves_figure", "direction_label"]

log = logging.getLogger(__name__)
_COLOURS = {"impact": "red", "accel": "gold", "ok": "white"}
_STYLES = ["-", "--", "-.", ":", (0, (5, 1)), (0, (3, 1, 1, 1))]


def direction_label(deg: float) -> str:
    """``front-to-back`` (0), ``side-to-side`` (90) or ``30deg``."""
    return {0.0: "front-to-back", 90.0: "side-to-side"}.get(float(deg), f"{deg:g}deg")


def _plt():  # type: ignore[no-untyped-def]
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def peak_figure(df: pd.DataFrame, ecc: float, direction: float, path: Path, title: str = "") -> Path:
    """Three panels (bearing displacement, cabinet acceleration, rotation) vs scale, a line per N."""
    plt = _plt()
    sel = df[(df["ecc_m"] == ecc) & (df["direction_deg"] == direction)]
    fig, axes = plt.subplots(3, 1, figsize=(6.5, 9.0), sharex=True)
    cols = [("d_max_m", 100.0, "peak bearing displacement (cm)"), ("a_max_g", 1.0, "peak cabinet acceleration at centroid (g)"),
            ("theta_max_rad", 180.0 / math.pi, "peak rotation (deg)")]
    for k, (n, g) in enumerate(sel.groupby("n_cabinets")):
        g = g.sort_values("scale")
        for ax, (col, f, _lab) in zip(axes, cols):
            ax.plot(g["scale"], g[col] * f, color="black", linestyle=_STYLES[k % len(_STYLES)], lw=1.0,
                    label=f"N = {n}", zorder=1)
            ax.scatter(g["scale"], g[col] * f, c=[_COLOURS[s] for s in g["status"]], edgecolors="black",
                       s=28, zorder=2, linewidths=0.7)
    axes[0].axhline(18.0, color="red", lw=0.6, ls=":")
    axes[1].axhline(0.3, color="goldenrod", lw=0.6, ls=":")
    for ax, (_c, _f, lab), letter in zip(axes, cols, "abc"):
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
        ax.set_title(f"({letter})", loc="left", fontsize=9)
    axes[1].set_yscale("log")
    axes[0].legend(fontsize=8, loc="upper left")
    axes[-1].set_xlabel("ground motion scaling (%)")
    fig.suptitle(title or f"e = {ecc * 100:g} cm, {direction_label(direction)}", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def curves_figure(curves: pd.DataFrame, direction: float, path: Path, title: str = "") -> Path:
    """Fig 5.11: (a) break scale vs N per eccentricity, (b) vs eccentricity per N."""
    plt = _plt()
    c = curves[curves["direction_deg"] == direction]
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4.2), sharey=True)
    for k, (e, g) in enumerate(c.groupby("ecc_m")):
        g = g.sort_values("n_cabinets")
        a.plot(g["n_cabinets"], g["break_scale"], marker="o", ls=_STYLES[k % len(_STYLES)], label=f"e = {e * 100:g} cm")
    for k, (n, g) in enumerate(c.groupby("n_cabinets")):
        g = g.sort_values("ecc_m")
        b.plot(g["ecc_m"] * 100, g["break_scale"], marker="s", ls=_STYLES[k % len(_STYLES)], label=f"N = {n}")
    ns = sorted(c["n_cabinets"].unique())
    a.set_xscale("log", base=2)
    a.set_xticks(ns, [str(n) for n in ns])
    a.set_xlabel("number of cabinets N")
    b.set_xlabel("eccentricity e (cm)")
    a.set_ylabel("largest GM scaling without impact (%)")
    for ax, letter in ((a, "a"), (b, "b")):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        ax.set_title(f"({letter})", loc="left", fontsize=9)
    fig.suptitle(title or f"performance curves, {direction_label(direction)}", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_figures(results: pd.DataFrame, curves: pd.DataFrame, out_dir: Path) -> list[Path]:
    """All figures into ``out_dir``: ``peaks_<motion>_<direction>_e<cm>.png`` and ``curves_<motion>_<direction>.png``."""
    out: list[Path] = []
    for motion, df in results.groupby("motion"):
        tag = "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in str(motion))
        for d in sorted(df["direction_deg"].unique()):
            lab = direction_label(d)
            for e in sorted(df["ecc_m"].unique()):
                p = out_dir / f"peaks_{tag}_{lab}_e{e * 100:g}cm.png"
                out.append(peak_figure(df, e, d, p, f"{motion}: e = {e * 100:g} cm, {lab}"))
            cv = curves[curves["motion"] == motion]
            out.append(curves_figure(cv, d, out_dir / f"curves_{tag}_{lab}.png", f"{motion}: performance curves, {lab}"))
    log.info("wrote %d figures to %s", len(out), out_dir)
    return out
