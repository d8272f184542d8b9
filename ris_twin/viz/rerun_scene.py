"""MCAP bag -> Rerun recording (.rrd): the 3D shake-table scene, the response series, the alarms.

Everything is logged column-wise: one ``rr.send_columns`` per entity over the whole run, timeline
``time`` = sample stamp (s); fixed geometry and styles are ``static=True``; the layout is
:func:`ris_twin.viz.blueprint.default_blueprint`. See docs/viz.md for the entity tree.
"""
from __future__ import annotations

import logging
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import rerun as rr

from ris_twin.model import bearing_positions
from ris_twin.viz import _scene3d as scene
from ris_twin.viz._series import log_loop, log_series, time_column
from ris_twin.viz.blueprint import default_blueprint
from ris_twin.viz.errors import VizError
from ris_twin.viz.quantities import measured_history, twin_history
from ris_twin.viz.run_data import load_run

if TYPE_CHECKING:
    from numpy.typing import NDArray

    from ris_twin.viz.quantities import History
    from ris_twin.viz.run_data import RunData

__all__ = ["RrdReport", "bag_to_rrd", "impacts_of", "log_alarms", "rerun_binary"]

log = logging.getLogger(__name__)
APP_ID = "ris_twin"
MEASURED_RATE_HZ = 256.0
"""Rate of the measured pose solved from the string pots when the bag has no /ris/measured/pose."""
_LEVEL = {0: "INFO", 1: "WARN", 2: "ERROR", 3: "WARN"}


@dataclass(frozen=True, slots=True)
class RrdReport:
    """What :func:`bag_to_rrd` wrote.

    Attributes:
        rrd_path: the .rrd file. samples: input samples of the table stream. frames: 3D frames.
        rows: entity path -> rows sent (time series and per-frame entities). alarms: TextLog rows.
        impacts: impact markers. warnings: reading problems (a truncated bag...). seconds: wall time.
        open_command: the command that opens the recording.
    """

    rrd_path: Path
    samples: int
    frames: int
    rows: dict[str, int]
    alarms: int
    impacts: int
    warnings: tuple[str, ...]
    seconds: float

    @property
    def open_command(self) -> str:
        """``rerun RUN.rrd``."""
        return f"rerun {self.rrd_path}"


def rerun_binary() -> str:
    """The ``rerun`` viewer executable: next to the running Python (a venv), else on PATH."""
    import shutil
    import sys

    cand = Path(sys.executable).with_name("rerun")
    return str(cand) if cand.exists() else (shutil.which("rerun") or "rerun")


def impacts_of(t: NDArray[np.float64], r_norm: NDArray[np.float64], r_max: float, quiet_s: float = 0.25
               ) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Impacts: a ball passing the lip (``|r_i| > r_max``) after at least ``quiet_s`` inside it (a ball
    chattering on the lip is one impact).

    Returns:
        (sample indices (m,), 0-based bearings (m,)), in time order.
    """
    ks, bs = [], []
    for i in range(r_norm.shape[1]):
        past = r_norm[:, i] > r_max
        edge = np.flatnonzero(np.diff(past.astype(np.int8), prepend=np.int8(0)))
        rise, fall = edge[past[edge]], edge[~past[edge]]
        if rise.size == 0:
            continue
        j = np.searchsorted(fall, rise) - 1  # the fall before each rise
        keep = (j < 0) | (t[rise] - t[fall[np.maximum(j, 0)]] >= quiet_s)
        ks.append(rise[keep])
        bs.append(np.full(int(keep.sum()), i))
    if not ks:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    k, b = np.concatenate(ks), np.concatenate(bs)
    order = np.argsort(k, kind="stable")
    return k[order].astype(np.int64), b[order].astype(np.int64)


def log_alarms(rec: rr.RecordingStream, run: RunData, extra: list[tuple[float, str, str]]) -> int:
    """Alarm transitions (and ``extra`` (t, level, text) rows) as one TextLog column on ``alarms``."""
    rows = [(a.t, _LEVEL.get(a.level, "WARN"), f"[{a.kind}] {a.level_name}: {a.message}") for a in run.alarms]
    rows += extra
    rows = [r for r in rows if np.isfinite(r[0])]
    if not rows:
        rr.log("alarms", rr.TextLog("no alarms recorded", level="INFO"), static=True, recording=rec)
        return 0
    rows.sort(key=lambda r: r[0])
    rr.send_columns("alarms", [time_column(np.array([r[0] for r in rows]))],
                    rr.TextLog.columns(text=[r[2] for r in rows], level=[r[1] for r in rows]), recording=rec)
    return len(rows)


def _stride(rate: float, want: float | None) -> int:
    if want is None or want <= 0 or want >= rate:
        return 1
    return max(1, round(rate / want))


def _loop_bounds(h: History | None, g: float) -> tuple[float, float, float, float] | None:
    """Robust (99th percentile, padded) ranges of the loop: x = u_long [cm], y = a_long [% g]."""
    if h is None:
        return None
    x, y = 100.0 * h.u_long, 100.0 * h.a_long / g
    x, y = x[np.isfinite(x)], y[np.isfinite(y)]
    if x.size < 2 or y.size < 2:  # noqa: PLR2004
        return None
    xr = 1.15 * max(float(np.abs(x).max()), 1e-3)
    yr = 1.3 * max(float(np.percentile(np.abs(y), 99.0)), 1e-3)
    return (-xr, xr, -yr, yr)


def bag_to_rrd(bag_path: str | Path, rrd_path: str | Path | None = None, *, spawn: bool = False,
               scene_rate_hz: float = 30.0, series_rate_hz: float | None = 1024.0, trail_s: float = 0.5) -> RrdReport:
    """Convert a ris_twin bag into a Rerun recording.

    Args:
        bag_path: .mcap file or rosbag2 directory (needs /ris/table/motion; uses every other
            contract topic it finds).
        rrd_path: output (default: the bag path with suffix ``.rrd``).
        spawn: also open the recording in a Rerun viewer (a detached ``rerun RUN.rrd``).
        scene_rate_hz: 3D frames per second of sample time (decimation of the 3D scene).
        series_rate_hz: decimate the time series to about this rate, keeping the largest |value|
            of each window (None or 0: every sample).
        trail_s: length of the ball trails (s).

    Returns:
        An :class:`RrdReport`.

    Raises:
        MissingTopicsError: no /ris/table/motion (lists what the bag holds).
        VizError: unreadable bag, bad options.
    """
    start = time.perf_counter()
    if not scene_rate_hz > 0 or not trail_s >= 0:
        raise VizError("bag_to_rrd(scene_rate_hz, trail_s)", (scene_rate_hz, trail_s), "must be > 0 and >= 0")
    run = load_run(bag_path, purpose="ris-twin view")
    out = Path(rrd_path) if rrd_path is not None else Path(bag_path).with_suffix(".rrd")
    p = run.params
    tm = run.table
    rate = run.rate_hz if run.rate_hz > 0 else 1.0
    s_series = _stride(rate, series_rate_hz)
    s_scene = _stride(rate, scene_rate_hz)
    twin = twin_history(run)
    s_meas = _stride(rate, min(series_rate_hz or rate, MEASURED_RATE_HZ))
    meas = measured_history(run, s_meas, prefer_topic=True) \
        if ("string_pots" in run.blocks or "measured_pose" in run.poses) else None
    rec = rr.RecordingStream(APP_ID, recording_id=f"ris_twin:{Path(bag_path).name}")
    out.parent.mkdir(parents=True, exist_ok=True)
    rec.save(out, default_blueprint=default_blueprint(p.n_cabinets, measured=meas is not None, twin=twin is not None,
                                                      loop_bounds=_loop_bounds(twin if twin is not None else meas,
                                                                               p.gravity)))
    scene.log_geometry(rec, p, measured=meas is not None)
    rows: dict[str, int] = {}
    # 3D: frames at scene rate on the twin's stamps (else the table's)
    base_t = twin.t if twin is not None else tm.data[:, 0]
    fidx = np.arange(0, base_t.size, s_scene)
    ft = base_t[fidx]
    td = np.column_stack([np.interp(ft, tm.data[:, 0], tm.col("d_x")), np.interp(ft, tm.data[:, 0], tm.col("d_y"))])
    xi = bearing_positions(p)
    balls = None if twin is None or twin.r is None else xi[None, :, :] + twin.r[fidx]
    scene.log_table_and_balls(rec, ft, td, balls, round(trail_s * scene_rate_hz))
    rows["world/table"] = int(ft.size)
    if twin is not None:
        scene.log_platform(rec, "world/table/platform", ft, np.column_stack([twin.u[fidx], twin.theta[fidx]]))
        rows["world/table/platform"] = rows["world/table/balls"] = int(ft.size)
    if meas is not None:
        mp = np.column_stack([meas.u, meas.theta])
        scene.log_platform(rec, "world/table/platform_measured", meas.t, mp)
        rows["world/table/platform_measured"] = int(meas.t.size)
    extra: list[tuple[float, str, str]] = []
    imp_t, imp_r = np.zeros(0), np.zeros(0)
    if twin is not None and twin.r is not None and twin.r_norm is not None:
        k, i = impacts_of(twin.t, twin.r_norm, p.bowl.r_max)
        imp_t, imp_r = twin.t[k], twin.r_norm[k, i]
        scene.log_impacts(rec, imp_t, xi[i] + twin.r[k, i], i + 1)
        extra = [(float(twin.t[a]), "ERROR", f"[impact] ball of bearing {b + 1} passed the bowl lip "
                  f"(|r| = {twin.r_norm[a, b]:.4f} m > r_max = {p.bowl.r_max:g} m)") for a, b in zip(k, i)]
        rows["world/table/impacts"] = int(k.size)
    # series (decimated copies only when asked)
    e_l, e_t = run.axes
    tda, taa = tm.data[:, 1:3], tm.data[:, 3:5]
    rows |= log_series(rec, twin, meas, tm.data[:, 0], np.column_stack([tda @ e_l, tda @ e_t]),
                       np.column_stack([taa @ e_l, taa @ e_t]), r_max=p.bowl.r_max, gravity=p.gravity,
                       impacts=(imp_t, imp_r), stride=s_series)
    src = twin if twin is not None else meas
    if src is not None:
        fi = fidx if src is twin else np.arange(src.t.size)
        rows |= log_loop(rec, src, p.gravity, fi, src.t[fi], max(1, round(rate / 200.0)) if src is twin else 1)
    for w in run.warnings:
        extra.append((float(tm.data[-1, 0]) if len(tm) else 0.0, "WARN", f"[bag] {w}"))
    n_alarms = log_alarms(rec, run, extra)
    rec.flush()
    rec.disconnect()
    if spawn:
        subprocess.Popen([rerun_binary(), str(out)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,  # noqa: S603
                         start_new_session=True)
    return RrdReport(out, len(tm), int(ft.size), rows, n_alarms, int(imp_t.size), run.warnings,
                     time.perf_counter() - start)
