"""MCAP bag -> Rerun recording (.rrd): the 3D shake-table scene, the response series, the alarms.

Everything is logged column-wise: one ``rr.send_columns`` per entity over the whole run, timeline
``time`` = sample stamp (s); fixed geometry and styles are ``static=True``; the layout is
:func:`ris_twin.viz.blueprint.default_blueprint`. See docs/viz.md for the entity tree.
"""
from __future__ import annotations

import logging
import math
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import rerun as rr

from ris_twin.model import LipOffsets, bearing_positions
from ris_twin.viz import _scene3d as scene
from ris_twin.viz._series import LoopSink, SeriesSink, log_limits, log_series, time_column
from ris_twin.viz.blueprint import default_blueprint
from ris_twin.viz.errors import VizError
from ris_twin.viz.quantities import measured_history, twin_history
from ris_twin.twin.recorded import RunStream

if TYPE_CHECKING:
    from numpy.typing import NDArray

    from ris_twin.viz.quantities import History
    from ris_twin.twin.recorded import Alarm

__all__ = ["ImpactDetector", "RrdReport", "bag_to_rrd", "impacts_of", "log_alarms", "rerun_binary"]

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


class ImpactDetector:
    """Impacts, sample by sample across windows: a ball passing a lip (its offset max(|r_i|, |q_i|)
    > r_max, :class:`ris_twin.model.LipOffsets`; any (k, n) offsets can be fed) after at
    least ``quiet_s`` inside it (a ball chattering on the lip is one impact). The state carried is,
    per bearing, whether the last sample was past the lip and when it last came back inside."""

    def __init__(self, n_bearings: int, r_max: float, quiet_s: float = 0.25) -> None:
        self.r_max, self.quiet_s = float(r_max), float(quiet_s)
        self._past = np.zeros(n_bearings, dtype=bool)
        self._fall = np.full(n_bearings, -np.inf)

    def update(self, t: NDArray[np.float64], r_norm: NDArray[np.float64]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """The impacts among the next samples: (indices into ``t`` (m,), 0-based bearings (m,)), in time order."""
        ks, bs = [], []
        for i in range(r_norm.shape[1]):
            past = r_norm[:, i] > self.r_max
            if past.size == 0:
                continue
            prev = np.concatenate([[self._past[i]], past[:-1]])
            rise, fall = np.flatnonzero(past & ~prev), np.flatnonzero(~past & prev)
            if rise.size:
                j = np.searchsorted(fall, rise) - 1  # the fall before each rise (-1: before this window)
                tf = np.where(j >= 0, t[fall[np.maximum(j, 0)]] if fall.size else -np.inf, self._fall[i])
                keep = t[rise] - tf >= self.quiet_s
                ks.append(rise[keep])
                bs.append(np.full(int(keep.sum()), i))
            if fall.size:
                self._fall[i] = t[fall[-1]]
            self._past[i] = past[-1]
        if not ks:
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
        k, b = np.concatenate(ks), np.concatenate(bs)
        order = np.argsort(k, kind="stable")
        return k[order].astype(np.int64), b[order].astype(np.int64)


def impacts_of(t: NDArray[np.float64], r_norm: NDArray[np.float64], r_max: float, quiet_s: float = 0.25
               ) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Impacts of a whole history (:class:`ImpactDetector`): (sample indices (m,), 0-based bearings (m,))."""
    return ImpactDetector(r_norm.shape[1], r_max, quiet_s).update(t, r_norm)


def _stride(rate: float, want: float | None) -> int:
    if want is None or want <= 0 or want >= rate:
        return 1
    return max(1, round(rate / want))


def _impact_text(twin: History, k: int, i: int, r_max: float) -> str:
    """The alarms-log row of an impact: the bearing, the bowl whose lip the ball passed, its offset."""
    assert twin.r_norm is not None  # noqa: S101 - only called with the twin's ball radii
    r = float(twin.r_norm[k, i])
    if twin.q_norm is None or LipOffsets(twin.r_norm, twin.q_norm).bowl(k, i) == "lower":
        which, name, v = "lower", "r", r
    else:
        which, name, v = "upper", "q", float(twin.q_norm[k, i])
    return f"[impact] ball of bearing {i + 1} passed the {which} bowl's lip (|{name}| = {v:.4f} m > r_max = {r_max:g} m)"


def _focus(peak: tuple[float, float], impacts: NDArray[np.float64], t_range: tuple[float, float], half_s: float = 2.0
           ) -> tuple[float, float]:
    """The time range the viewer opens on: around the first impact, else around the largest platform
    displacement, ``half_s`` either side (clamped to the run)."""
    tc = float(impacts[0]) if impacts.size else peak[1]
    lo, hi = max(t_range[0], tc - half_s), min(t_range[1], tc + half_s)
    return (lo, hi) if hi > lo else t_range


def log_alarms(rec: rr.RecordingStream, alarms: list[Alarm], extra: list[tuple[float, str, str]]) -> int:
    """Alarm transitions (and ``extra`` (t, level, text) rows) as one TextLog column on ``alarms``."""
    rows = [(a.t, _LEVEL.get(a.level, "WARN"), f"[{a.kind}] {a.level_name}: {a.message}") for a in alarms]
    rows += extra
    rows = [r for r in rows if np.isfinite(r[0])]
    if not rows:
        rr.log("alarms", rr.TextLog("no alarms recorded", level="INFO"), static=True, recording=rec)
        return 0
    rows.sort(key=lambda r: r[0])
    rr.send_columns("alarms", [time_column(np.array([r[0] for r in rows]))],
                    rr.TextLog.columns(text=[r[2] for r in rows], level=[r[1] for r in rows]), recording=rec)
    return len(rows)


def bag_to_rrd(bag_path: str | Path, rrd_path: str | Path | None = None, *, spawn: bool = False,
               scene_rate_hz: float = 30.0, series_rate_hz: float | None = 1024.0, trail_s: float = 0.5,
               window_s: float = 20.0) -> RrdReport:
    """Convert a ris_twin bag into a Rerun recording, streaming: the bag is read and logged in
    windows of ``window_s`` of sample time (:class:`ris_twin.twin.recorded.RunStream`), so memory is
    one window, not the log; the decimations, trails and impact detection carry their state across
    windows, so the recording does not depend on the window length.

    Args:
        bag_path: .mcap file or rosbag2 directory (needs /ris/table/motion; uses every other
            contract topic it finds).
        rrd_path: output (default: the bag path with suffix ``.rrd``).
        spawn: also open the recording in a Rerun viewer (a detached ``rerun RUN.rrd``).
        scene_rate_hz: 3D frames per second of sample time (decimation of the 3D scene).
        series_rate_hz: decimate the time series to about this rate, keeping the largest |value|
            of each window (None or 0: every sample).
        trail_s: length of the ball trails (s).
        window_s: sample time read and logged at once (s).

    Returns:
        An :class:`RrdReport`.

    Raises:
        MissingTopicsError: no /ris/table/motion (lists what the bag holds).
        VizError: unreadable bag, bad options.
    """
    start = time.perf_counter()
    if not scene_rate_hz > 0 or not trail_s >= 0:
        raise VizError("bag_to_rrd(scene_rate_hz, trail_s)", (scene_rate_hz, trail_s), "must be > 0 and >= 0")
    if not 0 < window_s < math.inf:
        raise VizError("view --window (window_s)", window_s, "must be a finite number of seconds > 0")
    stream = RunStream(bag_path, purpose="ris-twin view", window_s=window_s, max_pending_s=max(120.0, 2 * window_s))
    out = Path(rrd_path) if rrd_path is not None else Path(bag_path).with_suffix(".rrd")
    head = stream.header
    p = head.params
    rate = head.rate_hz if head.rate_hz > 0 else 1.0
    s_scene = _stride(rate, scene_rate_hz)
    s_meas = _stride(rate, min(series_rate_hz or rate, MEASURED_RATE_HZ))
    has_twin = stream.has("twin_block")
    has_meas = stream.has("string_pots") or stream.has("measured_pose")
    rec = rr.RecordingStream(APP_ID, recording_id=f"ris_twin:{Path(bag_path).name}")
    out.parent.mkdir(parents=True, exist_ok=True)
    rec.save(out)  # the blueprint goes last: its loop bounds and time range need the whole run
    scene.log_geometry(rec, p, measured=has_meas)
    series = SeriesSink(rec, _stride(rate, series_rate_hz))
    table3d = scene.TableAndBalls(rec, round(trail_s * scene_rate_hz))
    loop = LoopSink(rec, p.gravity, max(1, round(rate / 200.0)), p.bowl.r_max)
    detector = ImpactDetector(p.n_bearings, p.bowl.r_max)
    xi = bearing_positions(p)
    e_l, e_t = head.axes
    rows: dict[str, int] = {}
    seen = {"base": 0, "string_pots": 0, "table": 0}
    imp_t: list[NDArray[np.float64]] = []
    imp_r: list[NDArray[np.float64]] = []
    extra: list[tuple[float, str, str]] = []
    peak = (0.0, stream.t_range[0])  # (|u|, t) of the largest platform displacement
    peak_pose: NDArray[np.float64] | None = None
    orbits: list[NDArray[np.float64]] = []  # ball centres at the scene frames (F, n, 2): ~1 MB per 10 min and ball
    for w in stream.windows():
        tm = w.blocks.get("table_motion")
        if tm is None or len(tm) == 0:
            continue  # the twin and the sensors are plotted against the table: a window without it is skipped
        seen["table"] += len(tm)
        twin = twin_history(w)
        meas = None
        if has_meas:
            sp = w.blocks.get("string_pots")
            first = (-seen["string_pots"]) % s_meas  # keep the stride's phase across windows
            seen["string_pots"] += len(sp) if sp is not None else 0
            if not stream.has("measured_pose") or len(w.poses.get("measured_pose", ())):  # one source for the run
                meas = measured_history(w, s_meas, prefer_topic=True, start=first)
        # 3D: frames at scene rate on the twin's stamps (else the table's)
        base_t = twin.t if twin is not None else tm.data[:, 0]
        fidx = np.arange((-seen["base"]) % s_scene, base_t.size, s_scene)
        seen["base"] += base_t.size
        ft = base_t[fidx]
        td = np.column_stack([np.interp(ft, tm.data[:, 0], tm.col("d_x")), np.interp(ft, tm.data[:, 0], tm.col("d_y"))])
        balls = None if twin is None or twin.r is None else xi[None, :, :] + twin.r[fidx]
        table3d.add(ft, td, balls)
        if balls is not None:
            orbits.append(balls)
        if twin is not None:
            scene.log_platform(rec, "world/table/platform", ft, np.column_stack([twin.u[fidx], twin.theta[fidx]]))
            rows["world/table/platform"] = rows.get("world/table/platform", 0) + int(ft.size)
        if meas is not None and meas.t.size:
            scene.log_platform(rec, "world/table/platform_measured", meas.t, np.column_stack([meas.u, meas.theta]))
            rows["world/table/platform_measured"] = rows.get("world/table/platform_measured", 0) + int(meas.t.size)
        if twin is not None and twin.r is not None and (lip := twin.lip) is not None:
            k, i = detector.update(twin.t, lip)
            if k.size:
                imp_t.append(twin.t[k])
                imp_r.append(lip[k, i])
                scene.log_impacts(rec, twin.t[k], xi[i] + twin.r[k, i], i + 1)
                extra += [(float(twin.t[a]), "ERROR", _impact_text(twin, a, b, p.bowl.r_max)) for a, b in zip(k, i)]
        src = twin if twin is not None else meas
        if src is not None and src.t.size:
            un = np.hypot(src.u[:, 0], src.u[:, 1])
            j = int(np.nanargmax(un)) if np.isfinite(un).any() else -1
            if j >= 0 and un[j] > peak[0]:
                peak = (float(un[j]), float(src.t[j]))
                peak_pose = np.array([src.u[j, 0], src.u[j, 1], src.theta[j]])
            loop.add(src, fidx if src is twin else np.arange(src.t.size), src.t[fidx] if src is twin else src.t)
        tda, taa = tm.data[:, 1:3], tm.data[:, 3:5]
        log_series(series, twin, meas, tm.data[:, 0], np.column_stack([tda @ e_l, tda @ e_t]),
                   np.column_stack([taa @ e_l, taa @ e_t]), gravity=p.gravity)
    rows |= series.close()
    t_range = stream.t_range
    it = np.concatenate(imp_t) if imp_t else np.zeros(0)
    rows |= log_limits(rec, *t_range, r_max=p.bowl.r_max if has_twin else None,
                       impacts=(it, np.concatenate(imp_r) if imp_r else np.zeros(0)))
    if table3d.frames:
        rows["world/table"] = table3d.frames
        if has_twin:
            rows["world/table/balls"] = table3d.frames
    if it.size:
        rows["world/table/impacts"] = int(it.size)
    rows |= loop.close()
    if orbits:
        scene.log_orbits(rec, np.concatenate(orbits))
        orbits.clear()
    if peak_pose is not None and peak[0] > 0:
        scene.log_peak_pose(rec, p, peak_pose, f"largest |u| = {peak[0]:.3f} m at t = {peak[1]:.2f} s")
    warnings = tuple(stream.warnings)
    for wmsg in warnings:
        extra.append((t_range[1], "WARN", f"[bag] {wmsg}"))
    n_alarms = log_alarms(rec, stream.alarms, extra)
    rr.send_blueprint(default_blueprint(p.n_cabinets, measured=has_meas, twin=has_twin, loop_bounds=loop.bounds(),
                                        focus=_focus(peak, it, t_range)),
                      make_active=True, make_default=True, recording=rec)
    rec.flush()
    rec.disconnect()
    if spawn:
        subprocess.Popen([rerun_binary(), str(out)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,  # noqa: S603
                         start_new_session=True)
    return RrdReport(out, seen["table"], table3d.frames, rows, n_alarms, int(it.size), warnings,
                     time.perf_counter() - start)
