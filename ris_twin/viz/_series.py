"""Time series of the Rerun recording, sent columnar (``send_columns``) window by window.

Entities (timeline ``time`` = sample stamp in s; SI except ``*_g`` and the loop's mm / % g):
``plots/displacement/{u_long,u_trans}`` (twin) and ``.../{u_long,u_trans}_measured``,
``plots/rotation/{theta,theta_measured}`` (rad), ``plots/balls/ball_i`` (max(|r_i|, |q_i|), the ball's
offset from the centre of the nearer-to-lip of its two bowls) and ``plots/balls/r_max``,
``plots/balls/impacts``, ``plots/cabinet_accel/a_j_g`` with ``plots/cabinet_accel/limit_*``,
``plots/table/{d_long,d_trans}`` (m) and ``plots/table/{a_long,a_trans}_g``,
``plots/platform_accel/{a_long,a_long_measured}_g``, ``loop/path``, ``loop/axes`` and ``loop/now`` (2D loop:
x = u_long [mm], y = -a_long [% g], see :class:`LoopSink`).
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import rerun as rr

from ris_twin.viz._decimate import decimate, peak_indices

if TYPE_CHECKING:
    from numpy.typing import NDArray

    from ris_twin.viz.quantities import History

__all__ = ["LIMITS_G", "LoopSink", "SeriesSink", "decimate", "log_limits", "log_series", "time_column"]

LIMITS_G = (0.25, 0.30, 0.33)
_TWIN, _MEAS = (70, 130, 220), (255, 170, 40)
_PALETTE = [(70, 130, 220), (230, 110, 60), (80, 190, 120), (200, 80, 200), (220, 200, 60), (90, 200, 220),
            (160, 110, 70), (240, 120, 160)]


def _style(rec: rr.RecordingStream, path: str, name: str, color: tuple[int, int, int], width: float = 1.5) -> None:
    rr.log(path, rr.SeriesLines(colors=[color], names=[name], widths=[width]), static=True, recording=rec)


def time_column(t: NDArray[np.float64]) -> rr.TimeColumn:
    """Timeline ``time`` of stamps in s (sent as int64 ns: 20x faster than floats)."""
    return rr.TimeColumn("time", duration=np.round(t * 1e9).astype(np.int64).view("timedelta64[ns]"))


def _send(rec: rr.RecordingStream, path: str, t: NDArray[np.float64], v: NDArray[np.float64]) -> int:
    if v.size == 0:
        return 0
    rr.send_columns(path, [time_column(t)], rr.Scalars.columns(scalars=v), recording=rec)
    return int(v.size)


class SeriesSink:
    """Scalar series sent window by window: :func:`decimate` over the whole run, with the partial
    group (and, until two groups have come, everything) carried to the next window, so the rows
    sent do not depend on where the windows fall. Styles are logged once, static."""

    def __init__(self, rec: rr.RecordingStream, stride: int) -> None:
        self.rec, self.stride = rec, max(1, int(stride))
        self.rows: dict[str, int] = {}
        self._tail: dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}
        self._seen: dict[str, int] = {}

    def add(self, path: str, name: str, color: tuple[int, int, int], t: NDArray[np.float64], v: NDArray[np.float64],
            width: float = 1.5) -> None:
        """Append samples (t (k,), v (k,)) of the series ``path`` (styled ``name``/``color`` once)."""
        if path not in self.rows:
            _style(self.rec, path, name, color, width)
            self.rows[path] = 0
        ok = np.isfinite(v)
        t, v = (t, v) if ok.all() else (t[ok], v[ok])
        self._seen[path] = self._seen.get(path, 0) + v.size
        if path in self._tail:
            tt, tv = self._tail.pop(path)
            t, v = np.concatenate([tt, t]), np.concatenate([tv, v])
        s = self.stride
        if s == 1:
            self.rows[path] += _send(self.rec, path, t, v)
            return
        if self._seen[path] < 2 * s:  # a short series is kept whole (decimate): wait
            self._tail[path] = (t, v)
            return
        idx = peak_indices(v, s)
        self.rows[path] += _send(self.rec, path, t[idx], v[idx])
        m = idx.size * s
        if m < v.size:
            self._tail[path] = (t[m:].copy(), v[m:].copy())

    def close(self) -> dict[str, int]:
        """Send what is carried (the last partial group, or a short series whole); rows per path."""
        for path, (t, v) in self._tail.items():
            if self._seen[path] < 2 * self.stride:
                self.rows[path] += _send(self.rec, path, t, v)
            elif v.size:
                i = int(np.argmax(np.abs(v)))
                self.rows[path] += _send(self.rec, path, t[i:i + 1], v[i:i + 1])
        self._tail.clear()
        return self.rows


def _hline(rec: rr.RecordingStream, path: str, name: str, value: float, t0: float, t1: float,
           color: tuple[int, int, int]) -> None:
    rr.log(path, rr.SeriesLines(colors=[color], names=[name], widths=[1.0]), static=True, recording=rec)
    rr.send_columns(path, [time_column(np.array([t0, t1]))], rr.Scalars.columns(scalars=[value, value]),
                    recording=rec)


def log_series(sink: SeriesSink, twin: History | None, meas: History | None, table_t: NDArray[np.float64],
               table_d: NDArray[np.float64], table_a: NDArray[np.float64], *, gravity: float) -> None:
    """Send one window of every series to ``sink``.

    Args:
        twin, meas: the twin's and the measured platform's histories of the window.
        table_t, table_d, table_a: table stamps (k,), displacement (k, 2) and acceleration (k, 2),
            already in loading axes [long, trans] (m, m/s^2).
        gravity: g (m/s^2).
    """
    send = sink.add
    for src, sfx, col in ((twin, "", _TWIN), (meas, "_measured", _MEAS)):
        if src is None:
            continue
        who = "twin" if not sfx else "measured"
        send(f"plots/displacement/u_long{sfx}", f"u_long ({who}) [m]", col, src.t, src.u_long)
        send(f"plots/displacement/u_trans{sfx}", f"u_trans ({who}) [m]", tuple(c // 2 + 60 for c in col),
             src.t, src.u_trans, 1.0)
        send(f"plots/rotation/theta{sfx}", f"theta ({who}) [rad]", col, src.t, src.theta)
        send(f"plots/platform_accel/a_long{sfx}_g", f"a_long platform ({who}) [g]", col, src.t, src.a_long / gravity)
    if twin is not None and (lip := twin.lip) is not None:
        for i in range(lip.shape[1]):
            send(f"plots/balls/ball_{i + 1}", f"ball {i + 1}: max(|r|, |q|) [m]", _PALETTE[i % len(_PALETTE)], twin.t,
                 lip[:, i])
    if twin is not None and twin.cab_g is not None:
        for j in range(twin.cab_g.shape[1]):
            send(f"plots/cabinet_accel/a_{j + 1}_g", f"|a_{j + 1}| cabinet {j + 1} [g]", _PALETTE[j % len(_PALETTE)],
                 twin.t, twin.cab_g[:, j])
    send("plots/table/d_long", "table d_long (LVDT) [m]", (120, 120, 120), table_t, table_d[:, 0])
    send("plots/table/d_trans", "table d_trans [m]", (180, 180, 180), table_t, table_d[:, 1], 1.0)
    send("plots/table/a_long_g", "table a_long [g]", (170, 90, 200), table_t, table_a[:, 0] / gravity, 1.0)


def log_limits(rec: rr.RecordingStream, t0: float, t1: float, *, r_max: float | None,
               impacts: tuple[NDArray[np.float64], NDArray[np.float64]]) -> dict[str, int]:
    """The lines over the whole run (r_max, the 0.25/0.30/0.33 g limits) and the impact markers
    (stamps (m,), |r| at them (m,)); only with the twin's samples (``r_max`` not None)."""
    if r_max is None:
        return {}
    _hline(rec, "plots/balls/r_max", f"r_max = {r_max:g} m", r_max, t0, t1, (230, 40, 40))
    for lvl, col in zip(LIMITS_G, ((220, 200, 60), (240, 130, 40), (230, 40, 40))):
        _hline(rec, f"plots/cabinet_accel/limit_{lvl:.2f}", f"{lvl:.2f} g", lvl, t0, t1, col)
    if not impacts[0].size:
        return {}
    rr.log("plots/balls/impacts", rr.SeriesPoints(colors=[(230, 40, 40)], names=["impact"], markers=["cross"],
                                                  marker_sizes=[6.0]), static=True, recording=rec)
    return {"plots/balls/impacts": _send(rec, "plots/balls/impacts", impacts[0], impacts[1])}


class LoopSink:
    """The acceleration-vs-displacement loop (2D), window by window.

    Rerun's 2D view draws both axes at the same scale and y downwards, so the loop is drawn as
    x = u_long [mm], y = -a_long [% g] (upwards positive, as the thesis' Figs 3.1(d)-5.6(f)):
    the two ranges are of the same order for this isolator (~100 mm and ~50 % g at 100 % of the
    VERTEQ-II-like record, ~30 mm and ~15 % g for the pulse), so the loop is neither a line nor a
    dot (line widths are in UI points: negative radii). ``loop/path`` is the whole loop, blue while
    every ball is inside its bowl and red while one is past the lip (impacts) (every ``path_stride``-th sample, static, logged by
    :meth:`close` with the axes); ``loop/now`` is the current point, one row per scene frame.
    """

    X_SCALE, Y_SCALE = 1000.0, 100.0  # m -> mm, fraction of g -> % g

    def __init__(self, rec: rr.RecordingStream, gravity: float, path_stride: int, r_max: float | None = None) -> None:
        self.rec, self.gravity, self.path_stride, self.r_max = rec, gravity, max(1, int(path_stride)), r_max
        self._parts: list[NDArray[np.float64]] = []
        self._inside: list[NDArray[np.bool_]] = []
        self._seen = 0
        self.rows = 0

    def _xy(self, hist: History) -> NDArray[np.float64]:
        return np.column_stack([self.X_SCALE * hist.u_long, -self.Y_SCALE * hist.a_long / self.gravity])

    def add(self, hist: History, frames: NDArray[np.int64], frame_t: NDArray[np.float64]) -> None:
        """One window: ``hist`` (its samples), ``frames`` (indices into it of the scene frames)."""
        pts = self._xy(hist)
        first = (-self._seen) % self.path_stride
        self._seen += pts.shape[0]
        sub = pts[first::self.path_stride]
        ok = np.isfinite(sub).all(axis=1)
        self._parts.append(sub[ok])
        if self.r_max is not None and (lip := hist.lip) is not None:
            self._inside.append((lip[first::self.path_stride].max(axis=1) <= self.r_max)[ok])
        else:
            self._inside.append(np.ones(int(ok.sum()), dtype=bool))
        if frames.size:
            if self.rows == 0:
                rr.log("loop/now", rr.Points2D.from_fields(radii=[-5.0], colors=[(230, 40, 40)]), static=True,
                       recording=self.rec)
            rr.send_columns("loop/now", [time_column(frame_t)], rr.Points2D.columns(positions=pts[frames][:, None, :]),
                            recording=self.rec)
            self.rows += int(frames.size)

    def _collected(self) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
        """The path so far (m, 2) and its every-ball-inside mask (m,), joined once."""
        if len(self._parts) != 1:
            self._parts = [np.concatenate(self._parts) if self._parts else np.zeros((0, 2))]
            self._inside = [np.concatenate(self._inside) if self._inside else np.zeros(0, dtype=bool)]
        return self._parts[0], self._inside[0]

    def bounds(self) -> tuple[float, float, float, float] | None:
        """Ranges of the loop in the logged units, (x_min, x_max, y_min, y_max); None when too short.

        x: the peak |u_long|, padded. y: 1.5 x the 95th percentile of |a_long| over the samples with
        every ball inside its bowl (|r_i| <= r_max, when the twin's ball radii are known): what the
        bowls' restoring and damping forces produce (the loop of a cone is nearly a parallelogram, so
        its peak is within ~1.3 x the 95th percentile). Impact spikes run off the view: at 100 % of
        the VERTEQ-II-like record 3.6 % of the samples are past the lip and 2 % more near it, and the
        99th percentile of |a_long| is 6.4 g (0.11 g for the 95th inside), which would flatten the
        loop to a vertical line.
        """
        path, inside = self._collected()
        if path.shape[0] < 2:  # noqa: PLR2004
            return None
        ys = path[inside, 1] if inside.sum() >= 2 else path[:, 1]  # noqa: PLR2004
        xr = 1.15 * max(float(np.abs(path[:, 0]).max()), 0.1)
        yr = 1.5 * max(float(np.percentile(np.abs(ys), 95.0)), 0.1)
        return (-xr, xr, -yr, yr)

    def close(self) -> dict[str, int]:
        """Log the whole loop and its axes (static); rows of ``loop/now``."""
        if not self.draw():
            return {}
        return {"loop/now": self.rows} if self.rows else {}

    def draw(self) -> bool:
        """Log the loop so far and its axes (static: a later draw replaces it); False when too short."""
        bounds = self.bounds()
        if bounds is None:
            return False
        path, inside = self._collected()
        cut = np.flatnonzero(np.diff(inside.astype(np.int8))) + 1  # runs of "every ball inside" / "a ball past"
        lo, hi = np.concatenate([[0], cut]), np.concatenate([cut, [path.shape[0]]])
        strips = [path[i:min(j + 1, path.shape[0])] for i, j in zip(lo, hi)]  # each run ends on the next's first point
        colors = [(70, 130, 220) if inside[i] else (230, 60, 60) for i in lo]
        rr.log("loop/path", rr.LineStrips2D(strips, colors=colors, radii=[-1.0]), static=True, recording=self.rec)
        xr, yr = bounds[1], bounds[3]
        rr.log("loop/axes", rr.LineStrips2D([[[-xr, 0.0], [xr, 0.0]], [[0.0, yr], [0.0, -yr]]], colors=[(140, 140, 140)],
                                            radii=[-0.75], labels=["u_long [mm]", "a_long [% g]"], show_labels=True),
               static=True, recording=self.rec)
        return True
