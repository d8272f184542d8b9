"""Time series of the Rerun recording: one ``send_columns`` per entity over the whole run.

Entities (timeline ``time`` = sample stamp in s; SI except ``*_g`` and the loop's cm / % g):
``plots/displacement/{u_long,u_trans}`` (twin) and ``.../{u_long,u_trans}_measured``,
``plots/rotation/{theta,theta_measured}`` (rad), ``plots/balls/r_i`` and ``plots/balls/r_max``,
``plots/balls/impacts``, ``plots/cabinet_accel/a_j_g`` with ``plots/cabinet_accel/limit_*``,
``plots/table/{d_long,d_trans}`` (m) and ``plots/table/{a_long,a_trans}_g``,
``plots/platform_accel/{a_long,a_long_measured}_g``, ``loop/path`` and ``loop/now`` (2D loop).
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import rerun as rr

if TYPE_CHECKING:
    from numpy.typing import NDArray

    from ris_twin.viz.quantities import History

__all__ = ["LIMITS_G", "decimate", "log_loop", "log_series", "time_column"]

LIMITS_G = (0.25, 0.30, 0.33)
_TWIN, _MEAS = (70, 130, 220), (255, 170, 40)
_PALETTE = [(70, 130, 220), (230, 110, 60), (80, 190, 120), (200, 80, 200), (220, 200, 60), (90, 200, 220),
            (160, 110, 70), (240, 120, 160)]


def _style(rec: rr.RecordingStream, path: str, name: str, color: tuple[int, int, int], width: float = 1.5) -> None:
    rr.log(path, rr.SeriesLines(colors=[color], names=[name], widths=[width]), static=True, recording=rec)


def decimate(t: NDArray[np.float64], v: NDArray[np.float64], stride: int
             ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Peak-preserving decimation: of every ``stride`` consecutive samples keep the one of largest |v|
    (so peaks, impacts and lip crossings survive); NaNs are dropped first."""
    ok = np.isfinite(v)
    if not ok.all():
        t, v = t[ok], v[ok]
    if stride <= 1 or v.size < 2 * stride:
        return t, v
    m = v.size // stride * stride
    w = np.abs(v[:m]).reshape(-1, stride)
    idx = np.argmax(w, axis=1) + np.arange(0, m, stride)
    if m < v.size:
        idx = np.append(idx, m + int(np.argmax(np.abs(v[m:]))))
    return t[idx], v[idx]


def time_column(t: NDArray[np.float64]) -> rr.TimeColumn:
    """Timeline ``time`` of stamps in s (sent as int64 ns: 20x faster than floats)."""
    return rr.TimeColumn("time", duration=np.round(t * 1e9).astype(np.int64).view("timedelta64[ns]"))


def _send(rec: rr.RecordingStream, path: str, t: NDArray[np.float64], v: NDArray[np.float64], stride: int = 1) -> int:
    tt, vv = decimate(t, v, stride)
    if vv.size == 0:
        return 0
    rr.send_columns(path, [time_column(tt)], rr.Scalars.columns(scalars=vv), recording=rec)
    return int(vv.size)


def _hline(rec: rr.RecordingStream, path: str, name: str, value: float, t0: float, t1: float,
           color: tuple[int, int, int]) -> None:
    rr.log(path, rr.SeriesLines(colors=[color], names=[name], widths=[1.0]), static=True, recording=rec)
    rr.send_columns(path, [time_column(np.array([t0, t1]))], rr.Scalars.columns(scalars=[value, value]),
                    recording=rec)


def log_series(rec: rr.RecordingStream, twin: History | None, meas: History | None, table_t: NDArray[np.float64],
               table_d: NDArray[np.float64], table_a: NDArray[np.float64], *, r_max: float, gravity: float,
               impacts: tuple[NDArray[np.float64], NDArray[np.float64]], stride: int = 1) -> dict[str, int]:
    """Log every series; returns entity path -> rows sent.

    Args:
        twin, meas: the twin's and the measured platform's histories (decimated as wanted).
        table_t, table_d, table_a: table stamps (k,), displacement (k, 2) and acceleration (k, 2),
            already in loading axes [long, trans] (m, m/s^2).
        r_max: bowl lip radius (m). gravity: g (m/s^2).
        impacts: (stamps (m,), |r| at them (m,)).
        stride: peak-preserving decimation factor of the series (:func:`decimate`).
    """
    rows: dict[str, int] = {}

    def send(path: str, name: str, color: tuple[int, int, int], t: NDArray[np.float64], v: NDArray[np.float64],
             width: float = 1.5) -> None:
        _style(rec, path, name, color, width)
        rows[path] = _send(rec, path, t, v, stride)

    t_all = [x.t for x in (twin, meas) if x is not None] + [table_t]
    t0, t1 = float(min(x[0] for x in t_all if x.size)), float(max(x[-1] for x in t_all if x.size))
    for src, sfx, col in ((twin, "", _TWIN), (meas, "_measured", _MEAS)):
        if src is None:
            continue
        who = "twin" if not sfx else "measured"
        send(f"plots/displacement/u_long{sfx}", f"u_long ({who}) [m]", col, src.t, src.u_long)
        send(f"plots/displacement/u_trans{sfx}", f"u_trans ({who}) [m]", tuple(c // 2 + 60 for c in col),
             src.t, src.u_trans, 1.0)
        send(f"plots/rotation/theta{sfx}", f"theta ({who}) [rad]", col, src.t, src.theta)
        send(f"plots/platform_accel/a_long{sfx}_g", f"a_long platform ({who}) [g]", col, src.t, src.a_long / gravity)
    if twin is not None and twin.r_norm is not None:
        for i in range(twin.r_norm.shape[1]):
            send(f"plots/balls/r_{i + 1}", f"|r_{i + 1}| [m]", _PALETTE[i % len(_PALETTE)], twin.t, twin.r_norm[:, i])
        _hline(rec, "plots/balls/r_max", f"r_max = {r_max:g} m", r_max, t0, t1, (230, 40, 40))
        if impacts[0].size:
            rr.log("plots/balls/impacts", rr.SeriesPoints(colors=[(230, 40, 40)], names=["impact"], markers=["cross"],
                                                          marker_sizes=[6.0]), static=True, recording=rec)
            rows["plots/balls/impacts"] = _send(rec, "plots/balls/impacts", impacts[0], impacts[1])
    if twin is not None and twin.cab_g is not None:
        for j in range(twin.cab_g.shape[1]):
            send(f"plots/cabinet_accel/a_{j + 1}_g", f"|a_{j + 1}| cabinet {j + 1} [g]", _PALETTE[j % len(_PALETTE)],
                 twin.t, twin.cab_g[:, j])
        for lvl, col in zip(LIMITS_G, ((220, 200, 60), (240, 130, 40), (230, 40, 40))):
            _hline(rec, f"plots/cabinet_accel/limit_{lvl:.2f}", f"{lvl:.2f} g", lvl, t0, t1, col)
    send("plots/table/d_long", "table d_long (LVDT) [m]", (120, 120, 120), table_t, table_d[:, 0])
    send("plots/table/d_trans", "table d_trans [m]", (180, 180, 180), table_t, table_d[:, 1], 1.0)
    send("plots/table/a_long_g", "table a_long [g]", (170, 90, 200), table_t, table_a[:, 0] / gravity, 1.0)
    return rows


def log_loop(rec: rr.RecordingStream, hist: History, gravity: float, frames: NDArray[np.int64],
             frame_t: NDArray[np.float64], path_stride: int) -> dict[str, int]:
    """The acceleration-vs-displacement loop (2D): x = u_long [cm], y = a_long [% g].

    ``loop/path`` is the whole loop (static, every ``path_stride``-th sample); ``loop/now`` is the
    current point, one row per scene frame (``frames`` index ``hist``).
    """
    x, y = 100.0 * hist.u_long, 100.0 * hist.a_long / gravity
    ok = np.isfinite(x) & np.isfinite(y)
    pts = np.column_stack([x, y])
    path = pts[::path_stride][ok[::path_stride]]
    if path.shape[0] < 2:  # noqa: PLR2004
        return {}
    rr.log("loop/path", rr.LineStrips2D([path], colors=[(70, 130, 220)], radii=[0.08]), static=True, recording=rec)
    now = pts[frames][:, None, :]
    rr.log("loop/now", rr.Points2D.from_fields(radii=[0.8], colors=[(230, 40, 40)]), static=True, recording=rec)
    rr.send_columns("loop/now", [time_column(frame_t)], rr.Points2D.columns(positions=now),
                    recording=rec)
    return {"loop/now": int(frames.size)}
