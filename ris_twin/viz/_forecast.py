"""Impact forecasts in the Rerun recording (issue 11): :class:`ForecastSink` logs /ris/twin/forecast
(the live view's latest forecast at each display tick, a bag's recorded ones at close) as the balls'
and the platform's forecast paths, the contact and the lead-time series. Used by
:class:`ris_twin.viz.scene_log.RunLogger`; the entity tree is in docs/viz.md.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import rerun as rr

from ris_twin.viz import _scene3d as scene
from ris_twin.viz._series import time_column
from ris_twin.viz.markers import forecast_view

if TYPE_CHECKING:
    from numpy.typing import NDArray

    from ris_twin.model import PlatformParams
    from ris_twin.viz.markers import ForecastView

__all__ = ["FORECAST_PATHS", "ForecastSink", "forecast_topic"]

FORECAST_PATHS = ("world/table/forecast/balls", "world/table/forecast/platform", "world/table/forecast/contact",
                  "forecast/time_to_impact_s", "forecast/lip_offset_peak", "forecast/r_max")
"""The forecast's entities: the balls' paths (one strip each, the part past a lip in red), the platform
centre's path, the contact marker; the lead time, the forecast's peak max(|r_i|, |q_i|) and the lip r_max."""
_FC_COLOR, _FC_PAST, _FC_PLATFORM = (255, 200, 60), scene.IMPACT_COLOR, (70, 130, 220)
_FC_BATCH = 200
"""A bag's forecasts are sent this many at a time (one send_columns per entity)."""


def forecast_topic() -> str | None:
    """The forecast topic's name from the contract (key ``forecast``), None while the contract has none."""
    from ris_twin.io import ContractError, load_contract

    try:
        return load_contract().topic("forecast").name
    except ContractError:
        return None


class ForecastSink:
    """Impact forecasts -> the 3D paths and the lead-time series (entities :data:`FORECAST_PATHS`),
    column-wise, each forecast logged at its start stamp t0; an empty forecast (None) clears them.

    Args:
        rec: the recording stream. p: the platform.
    """

    def __init__(self, rec: rr.RecordingStream, p: PlatformParams) -> None:
        self.rec, self.p = rec, p
        fc = scene.platform_boxes(p)[1][0]
        self.centre, self.z_top = fc[:2], float(fc[2]) + scene.FRAME_T / 2 + 0.01
        self.rows: dict[str, int] = {}
        self.forecasts = self.cleared = 0
        self._styled = False
        self._tti_on = self._peak_on = False

    def _style(self) -> None:
        rec = self.rec
        rr.log("forecast/time_to_impact_s", rr.SeriesLines(colors=[_FC_PAST], names=["time to impact [s]"]),
               static=True, recording=rec)
        rr.log("forecast/lip_offset_peak", rr.SeriesLines(colors=[_FC_COLOR], names=["forecast max(|r_i|, |q_i|) [m]"]),
               static=True, recording=rec)
        rr.log("forecast/r_max", rr.SeriesLines(colors=[(200, 60, 60)], names=["lip r_max [m]"], widths=[1.0]),
               static=True, recording=rec)
        rr.log("world/table/forecast/contact", rr.Points3D.from_fields(radii=[scene.BALL_RADIUS * 1.4], colors=[_FC_PAST],
                                                                       show_labels=True), static=True, recording=rec)
        self._styled = True

    def add(self, items: list[tuple[float, ForecastView | None]]) -> None:
        """Log forecasts: (stamp (s), forecast or None = none) in time order; stamps not finite are left out."""
        items = [it for it in items if math.isfinite(it[0])]
        if not items:
            return
        if not self._styled:
            self._style()
        rec, z = self.rec, scene.BALL_RADIUS
        strips: list[NDArray[np.float64]] = []
        colors: list[tuple[int, int, int]] = []
        n_strips, plat, n_plat, pts, labels, n_pts = [], [], [], [], [], []
        tti: list[tuple[float, float | None]] = []
        peak: list[tuple[float, float | None]] = []
        for t, fv in items:
            if fv is None:
                self.cleared += 1
                n_strips.append(0)
                n_plat.append(0)
                n_pts.append(0)
                tti.append((t, None))
                peak.append((t, None))
                continue
            self.forecasts += 1
            k0 = len(strips)
            for i, k in enumerate(fv.past):
                xyz = np.column_stack([fv.balls[:, i, :], np.full(fv.t.size, z)])
                if k != 0 and xyz.shape[0] >= 2:  # noqa: PLR2004 - a strip needs two points
                    strips.append(xyz if k < 0 else xyz[:k])
                    colors.append(_FC_COLOR)
                if k >= 0:  # red from the segment that crosses the lip
                    strips.append(xyz[max(0, k - 1):])
                    colors.append(_FC_PAST)
            n_strips.append(len(strips) - k0)
            c, s_ = np.cos(fv.pose[:, 2]), np.sin(fv.pose[:, 2])
            cx, cy = self.centre
            plat.append(np.column_stack([fv.pose[:, 0] + c * cx - s_ * cy, fv.pose[:, 1] + s_ * cx + c * cy,
                                         np.full(fv.t.size, self.z_top)]))
            n_plat.append(1)
            hit = fv.contact
            if hit is not None:
                pts.append([*fv.balls[-1, hit[1] - 1], z])
                labels.append(fv.text())
            n_pts.append(int(hit is not None))
            tti.append((t, None if hit is None else hit[0]))
            peak.append((t, float(np.max(fv.lip_offset))))
        tc = time_column(np.array([t for t, _ in items]))
        rr.send_columns("world/table/forecast/balls", [tc],
                        rr.LineStrips3D.columns(strips=strips, colors=colors).partition(n_strips), recording=rec)
        rr.send_columns("world/table/forecast/platform", [tc],
                        rr.LineStrips3D.columns(strips=plat, colors=[_FC_PLATFORM] * len(plat)).partition(n_plat),
                        recording=rec)
        rr.send_columns("world/table/forecast/contact", [tc],
                        rr.Points3D.columns(positions=np.array(pts, dtype=np.float64).reshape(-1, 3),
                                            labels=labels).partition(n_pts), recording=rec)
        for path in FORECAST_PATHS[:3]:
            self.rows[path] = self.rows.get(path, 0) + len(items)
        self._tti_on = self._series("forecast/time_to_impact_s", tti, self._tti_on)
        self._peak_on = self._series("forecast/lip_offset_peak", peak, self._peak_on)
        shown = [t for t, v in peak if v is not None]
        if shown:
            self._scalars("forecast/r_max", np.array([shown[0], shown[-1]]), np.full(2, self.p.bowl.r_max))

    def _series(self, path: str, rows: list[tuple[float, float | None]], on: bool) -> bool:
        """Values where there are, a Clear (a gap in the line) where a value stops; whether the series is on."""
        tv, vv, tc = [], [], []
        for t, v in rows:
            if v is not None:
                tv.append(t)
                vv.append(v)
            elif on:
                tc.append(t)
            on = v is not None
        if tv:
            self._scalars(path, np.array(tv), np.array(vv))
        if tc:
            rr.send_columns(path, [time_column(np.array(tc))], rr.Clear.columns(is_recursive=[False] * len(tc)),
                            recording=self.rec)
            self.rows[path + " (cleared)"] = self.rows.get(path + " (cleared)", 0) + len(tc)
        return on

    def _scalars(self, path: str, t: NDArray[np.float64], v: NDArray[np.float64]) -> None:
        rr.send_columns(path, [time_column(t)], rr.Scalars.columns(scalars=v), recording=self.rec)
        self.rows[path] = self.rows.get(path, 0) + int(t.size)

    def add_bag(self, path: str | Path, run_id: str = "") -> int:
        """Log the forecasts a bag recorded (its contract forecast topic; blocks of another run left out),
        :data:`_FC_BATCH` at a time; forecasts logged (0: the bag has none)."""
        from ris_twin.io import block_run, decode_block, open_bag

        name = forecast_topic()
        before = self.forecasts + self.cleared
        with open_bag(path, strict=False) as r:
            if name is None or name not in r.topics():
                return 0
            batch: list[tuple[float, ForecastView | None]] = []
            lag = math.nan  # log time - t0 of the last forecast: an empty one (no stamp) is placed by its log time
            for _topic, log_ns, msg in r.read([name]):
                if run_id and (run := block_run(msg)) and run != run_id:
                    continue
                cols, data = decode_block(msg, source=name)
                fv = forecast_view(self.p, cols, data, source=name)
                if fv is not None:
                    lag = log_ns * 1e-9 - fv.t0
                batch.append((fv.t0 if fv is not None else log_ns * 1e-9 - lag, fv))
                if len(batch) >= _FC_BATCH:
                    self.add(batch)
                    batch = []
            self.add(batch)
        return self.forecasts + self.cleared - before
