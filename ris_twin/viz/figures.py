"""Matplotlib figures in the thesis' layout (Figs 3.1, 5.1-5.6).

Four panels: (a) displacements, (b) cabinet total accelerations (eq 5.6 at the cabinet centroid, the
thesis' point; for N = 1 that is O), (c) rotation, (d) acceleration versus displacement,
longitudinal = along the loading direction, transverse = perpendicular.
"""
from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ris_twin.model import cabinet_accelerations

if TYPE_CHECKING:
    from ris_twin.simulation import RunResult

__all__ = ["plot_run"]


def plot_run(res: RunResult, path: str | Path, title: str | None = None) -> None:
    """Write the four-panel figure of one run to ``path`` (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tr, p = res.trajectory, res.params
    phi = np.deg2rad(res.direction_deg)
    e_long = np.array([np.sin(phi), np.cos(phi)])
    e_trans = np.array([e_long[1], -e_long[0]])
    u_long, u_trans = tr.states[:, :2] @ e_long, tr.states[:, :2] @ e_trans
    a = cabinet_accelerations(p, tr.states, tr.acc, tr.ag)
    j = int(np.argmax(np.abs(a).max(axis=(0, 2))))
    g = p.gravity
    a_long, a_trans = a[:, j] @ e_long / g, a[:, j] @ e_trans / g
    fig, ax = plt.subplots(2, 2, figsize=(11, 7), constrained_layout=True)
    ax[0, 0].plot(tr.t, 100 * u_long, label="longitudinal")
    ax[0, 0].plot(tr.t, 100 * u_trans, label="transverse")
    ax[0, 0].set(xlabel="time [s]", ylabel="displacement [cm]", title="(a) platform displacement")
    ax[0, 1].plot(tr.t, a_long, label="longitudinal")
    ax[0, 1].plot(tr.t, a_trans, label="transverse")
    for lvl, style in ((0.25, ":"), (0.30, "--"), (0.33, "-.")):
        ax[0, 1].axhline(lvl, color="k", ls=style, lw=0.8)
        ax[0, 1].axhline(-lvl, color="k", ls=style, lw=0.8)
    ax[0, 1].set(xlabel="time [s]", ylabel="acceleration [g]", title=f"(b) cabinet {j + 1} total acceleration")
    ax[1, 0].plot(tr.t, np.rad2deg(tr.states[:, 2]))
    ax[1, 0].set(xlabel="time [s]", ylabel="rotation [deg]", title="(c) rotation")
    ax[1, 1].plot(100 * u_long, a_long, lw=0.6)
    ax[1, 1].set(xlabel="longitudinal displacement [cm]", ylabel="longitudinal acceleration [g]",
                 title="(d) acceleration vs displacement")
    if res.response.impact_time_s is not None:
        k = int(np.searchsorted(tr.t, res.response.impact_time_s))
        ax[0, 0].plot(tr.t[k], 100 * u_long[k], "ro", label="first impact")
        ax[0, 1].plot(tr.t[k], a_long[k], "ro")
    for axis in ax.flat:
        axis.grid(True, alpha=0.3)
    ax[0, 0].legend(loc="upper right")
    ax[0, 1].legend(loc="upper right")
    fig.suptitle(title or f"{res.motion_name} {res.scale_percent:g} %, N = {p.n_cabinets}, "
                 f"e = ({p.ecc_x:g}, {p.ecc_y:g}) m, {res.direction_deg:g} deg")
    fig.savefig(path, dpi=110)
    plt.close(fig)
