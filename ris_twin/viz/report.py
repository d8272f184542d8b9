"""report.md, report.json and the PNG figures of ``ris-twin analyze``."""
from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ris_twin.viz._decimate import peak_indices

if TYPE_CHECKING:
    from numpy.typing import NDArray

    from ris_twin.viz.analysis import Analysis
    from ris_twin.viz.quantities import History

__all__ = ["write_report"]

_MAX_POINTS = 20000
_STYLE = {"measured": ("tab:orange", "-"), "twin": ("tab:blue", "--"), "predicted": ("tab:green", "-.")}


def _dec(h: History, v: NDArray[np.float64] | None = None) -> NDArray[np.int64] | slice:
    """Samples to plot: at most ~_MAX_POINTS, the largest |v| of each group (impact spikes and peaks
    survive; plain striding would drop them); every sample of a short history."""
    stride = max(1, h.t.size // _MAX_POINTS)
    if stride == 1:
        return slice(None)
    vv = np.nan_to_num(np.asarray(h.u_long if v is None else v, dtype=np.float64))
    return peak_indices(vv, stride)


def _fig_response(a: Analysis, path: Path, gravity: float, title: str) -> None:
    """Six panels as thesis Figs 5.1-5.6: long/trans displacement, long/trans acceleration, rotation,
    acceleration vs displacement (every source the analysis has)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(3, 2, figsize=(12, 10), constrained_layout=True)
    for name, h in a.histories.items():
        col, ls = _STYLE.get(name, ("k", "-"))
        kw = {"color": col, "ls": ls, "lw": 0.9, "label": name}
        for axis, v, scale in ((ax[0, 0], h.u_long, 100.0), (ax[0, 1], h.u_trans, 100.0), (ax[1, 0], h.a_long, 1 / gravity),
                               (ax[1, 1], h.a_trans, 1 / gravity), (ax[2, 0], h.theta, 180.0 / np.pi)):
            s = _dec(h, v)
            axis.plot(h.t[s], scale * v[s], **kw)
        s = _dec(h, h.a_long)
        ax[2, 1].plot(100 * h.u_long[s], h.a_long[s] / gravity, **(kw | {"lw": 0.5}))
    labels = [("(a) longitudinal displacement", "time [s]", "u_long [cm]"),
              ("(b) transverse displacement", "time [s]", "u_trans [cm]"),
              ("(c) longitudinal acceleration", "time [s]", "a_long [g]"),
              ("(d) transverse acceleration", "time [s]", "a_trans [g]"),
              ("(e) rotation", "time [s]", "theta [deg]"),
              ("(f) acceleration vs displacement", "u_long [cm]", "a_long [g]")]
    for axis, (t, xl, yl) in zip(ax.flat, labels):
        axis.set(title=t, xlabel=xl, ylabel=yl)
        axis.grid(True, alpha=0.3)
    imp = a.summary["first_impact_s"].get("twin") or a.summary["first_impact_s"].get("predicted")
    if imp is not None:
        for axis in ax.flat[:5]:
            axis.axvline(imp, color="r", lw=0.8, ls=":")
    ax[0, 0].legend(loc="upper right")
    fig.suptitle(title)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _fig_free(a: Analysis, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fr = a.summary["free_response"]
    h = a.histories[fr["source"]]
    s = _dec(h)
    fig, ax = plt.subplots(figsize=(9, 4), constrained_layout=True)
    ax.plot(h.t[s], 100 * h.u_long[s], lw=0.9, label=f"u_long ({fr['source']})")
    ax.axvline(fr["t_start_s"], color="k", ls=":", lw=0.8, label="end of table motion")
    if fr["t_peak1_s"] is not None:
        ax.plot([fr["t_peak1_s"], fr["t_peak2_s"]], [100 * fr["u_peak1_m"], 100 * fr["u_peak2_m"]], "ro",
                label=f"u1, u2: T = {fr['period_s']:.3f} s, zeta = {100 * fr['damping_ratio']:.2f} %")
    ax.set(xlabel="time [s]", ylabel="displacement [cm]", title="Free response (eqs 3.1-3.2, n = 1)")
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def _f(x: Any, scale: float = 1.0, fmt: str = ".4g") -> str:
    return "n/a" if x is None else format(x * scale, fmt)


def _markdown(s: dict[str, Any], figs: list[str]) -> str:
    t = s["test"]
    lines = [f"# Test report: {Path(s['bag']).name}", ""]
    if s["warnings"]:
        lines += ["> **Warning**: " + w for w in s["warnings"]] + [""]
    lines += [f"- motion: {t['motion'] or 'unknown'} ({'pulse' if t['pulse'] else 'earthquake'}), scale "
              f"{t['scale_percent'] if t['scale_percent'] is not None else 'n/a'} %, direction {t['direction_deg']:g} deg "
              f"(longitudinal axis {t['longitudinal_axis']} in table axes)",
              f"- platform: N = {t['n_cabinets']}, e = ({t['ecc_m'][0]:g}, {t['ecc_m'][1]:g}) m; "
              f"{t['samples']} samples at {t['sample_rate_hz']:g} Hz, t = {t['t0_s']:.3f} .. {t['t1_s']:.3f} s",
              f"- table: peak displacement {_f(s['table_peaks']['d_long_m'], 100)} cm, "
              f"peak acceleration {_f(s['table_peaks']['a_long_g'])} g", "",
              "## Peak responses (thesis Fig 3.19)", "",
              "| source | u_long [cm] | u_trans [cm] | a_long [g] | a_trans [g] | theta [rad] | cabinet a_max [g] |",
              "|---|---|---|---|---|---|---|"]
    for k, p in s["peaks"].items():
        lines.append(f"| {k} | {_f(p['u_long_m'], 100)} | {_f(p['u_trans_m'], 100)} | {_f(p['a_long_g'])} | "
                     f"{_f(p['a_trans_g'])} | {_f(p['theta_rad'])} | {_f(p.get('cabinet_a_max_g'))} |")
    fi = s["first_impact_s"]
    lines += ["", "## Impacts and alarms", "",
              "- first impact (a ball past a bowl's lip, max(|r_i|, |q_i|) > r_max): " + ", ".join(f"{k} {_f(v, fmt='.4f')} s" for k, v in fi.items()),
              "- alarms raised: " + (", ".join(s["alarms_raised"]) or "none"), ""]
    raised = [a for a in s["alarms"] if a["level"] != "OK"]
    if raised:
        lines += ["| t [s] | kind | level | message |", "|---|---|---|---|"]
        lines += [f"| {a['t']:.4f} | {a['kind']} | {a['level']} | {a['message']} |" for a in raised[:50]]
        if len(raised) > 50:  # noqa: PLR2004
            lines.append(f"| ... | {len(raised) - 50} more | | |")
        lines.append("")
    if "free_response" in s:
        fr = s["free_response"]
        lines += ["## Free response (Table 3.1, eqs 3.1-3.2, n = 1)", "",
                  f"- source: {fr['source']} platform displacement after t = {fr['t_start_s']:.3f} s",
                  f"- natural period T = {_f(fr['period_s'])} s, damping ratio zeta = {_f(fr['damping_ratio'], 100)} %",
                  f"- peaks u1 = {_f(fr['u_peak1_m'], 100)} cm at {_f(fr['t_peak1_s'])} s, "
                  f"u2 = {_f(fr['u_peak2_m'], 100)} cm at {_f(fr['t_peak2_s'])} s", ""]
    if "comparison" in s:
        c = s["comparison"]
        lines += [f"## {c['other']} vs {c['reference']} (thesis Figs 5.1-5.6)", "",
                  f"| peak | {c['reference']} | {c['other']} | error | error [%] |", "|---|---|---|---|---|"]
        for k in ("u_long_m", "u_trans_m", "a_long_g", "a_trans_g", "theta_rad"):
            e = c.get(k)
            if e:
                lines.append(f"| {k} | {e['reference']:.4g} | {e['other']:.4g} | {e['error']:+.3g} | "
                             f"{_f(e['error_percent'], fmt='+.1f')} |")
        lines += ["", f"RMS differences: u_long {c['rms_u_long']:.3g} m, u_trans {c['rms_u_trans']:.3g} m, "
                  f"theta {c['rms_theta']:.3g} rad", ""]
    lines += ["## Figures", ""] + [f"![{f}]({f})" for f in figs] + [""]
    return "\n".join(lines)


def write_report(a: Analysis, out_dir: str | Path, gravity: float) -> list[Path]:
    """Write report.md, report.json, response.png (+ free_response.png for a pulse) into ``out_dir``."""
    d = Path(out_dir)
    d.mkdir(parents=True, exist_ok=True)
    s = a.summary
    t = s["test"]
    figs = ["response.png"]
    _fig_response(a, d / "response.png", gravity, f"{t['motion']} {t['direction_deg']:g} deg, N = {t['n_cabinets']}: "
                  + ", ".join(a.histories))
    if "free_response" in s:
        _fig_free(a, d / "free_response.png")
        figs.append("free_response.png")
    (d / "report.json").write_text(json.dumps(s, indent=2, sort_keys=True), encoding="utf-8")
    (d / "report.md").write_text(_markdown(s, figs), encoding="utf-8")
    return [d / "report.md", d / "report.json", *(d / f for f in figs)]
