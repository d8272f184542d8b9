"""The scene as RViz/Foxglove markers (visualization_msgs/Marker fields, no ROS import): deck, bowls
with their lip radius, top frame, cabinets and balls, in the table frame, from the same geometry as
the Rerun scene (:func:`ris_twin.viz._scene3d.platform_boxes`); and the impact forecast
(:class:`ForecastView`, the decoded /ris/twin/forecast block the Rerun scene draws too).

:func:`scene_markers` and :func:`forecast_markers` return plain :class:`MarkerSpec` records; the
viewer node copies them into a ``visualization_msgs/msg/MarkerArray`` (and tests read them back from a bag).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ris_twin.model import bearing_positions, lip_offsets
from ris_twin.viz._scene3d import BALL_RADIUS, DECK_T, platform_boxes
from ris_twin.viz.errors import VizError

if TYPE_CHECKING:
    from numpy.typing import NDArray

    from ris_twin.model import PlatformParams

__all__ = ["ADD", "CUBE", "CYLINDER", "DELETE", "LINE_STRIP", "SPHERE_LIST", "TEXT_VIEW_FACING", "ForecastView",
           "MarkerSpec", "forecast_markers", "forecast_view", "marker_count", "scene_markers"]

CUBE, CYLINDER, LINE_STRIP, SPHERE_LIST, TEXT_VIEW_FACING = 1, 3, 4, 7, 9
"""visualization_msgs/Marker type constants used here."""
ADD, DELETE = 0, 2
"""visualization_msgs/Marker action constants used here."""
FORECAST_NS = "forecast"
"""Namespace of the forecast markers: ids 0..n-1 the balls' paths, id n the text."""
FORECAST_LINE_W = 0.006
"""Width of a forecast path (m)."""
FORECAST_TEXT_H = 0.06
"""Height of the forecast text (m)."""
FORECAST_TEXT_Z = 0.35
"""The forecast text is drawn this high above the contact (m, table frame)."""
BOWL_T = 0.004
"""Drawn thickness of a bowl disc (m)."""
_RGBA = {"deck": (0.37, 0.37, 0.37, 1.0), "bowls": (0.16, 0.78, 0.47, 0.6), "platform": (0.27, 0.51, 0.86, 0.6),
         "cabinets": (0.59, 0.63, 0.69, 0.45), "balls": (0.9, 0.9, 0.94, 1.0), "forecast": (1.0, 0.78, 0.24, 1.0),
         "past_lip": (0.9, 0.16, 0.16, 1.0)}


@dataclass(frozen=True, slots=True)
class MarkerSpec:
    """One marker: namespace, id, type; pose (position (3,) m, quaternion (x, y, z, w)); scale (3,) (m:
    a CUBE's edge lengths, a CYLINDER's diameters and height, a SPHERE_LIST's sphere diameter, a
    LINE_STRIP's width in x, a TEXT's height in z); colour RGBA in [0, 1]; points (SPHERE_LIST centres,
    LINE_STRIP vertices, m); colors (one RGBA per point, or none); text (TEXT_VIEW_FACING); action
    (ADD, or DELETE: only ns and id count)."""

    ns: str
    id: int
    type: int
    position: tuple[float, float, float]
    orientation: tuple[float, float, float, float]
    scale: tuple[float, float, float]
    color: tuple[float, float, float, float]
    points: tuple[tuple[float, float, float], ...] = ()
    colors: tuple[tuple[float, float, float, float], ...] = ()
    text: str = ""
    action: int = ADD


def marker_count(p: PlatformParams) -> int:
    """Markers of one scene: deck + one bowl per bearing + top frame + N cabinets + the balls."""
    return 1 + p.n_bearings + 1 + p.n_cabinets + 1


def _quat(theta: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(theta / 2.0), math.cos(theta / 2.0))


def scene_markers(p: PlatformParams, pose: NDArray[np.float64] | None, balls: NDArray[np.float64] | None
                  ) -> list[MarkerSpec]:
    """The scene in the table frame.

    Args:
        p: the platform.
        pose: [u_x, u_y, theta] of the twin's top frame (m, m, rad); None = at rest.
        balls: (n, 2) ball centres xi_i + r_i (m); None = at the bowl centres.

    Returns:
        :func:`marker_count` markers: ``deck`` (CUBE), ``bowls`` (one CYLINDER per bearing, diameter
        2 r_max: the lip), ``platform`` (CUBE), ``cabinets`` (one CUBE each), ``balls`` (SPHERE_LIST).
    """
    xi = bearing_positions(p)
    ux, uy, th = (0.0, 0.0, 0.0) if pose is None else (float(pose[0]), float(pose[1]), float(pose[2]))
    c, s = math.cos(th), math.sin(th)
    span = np.ptp(xi, axis=0) + 0.5
    out = [MarkerSpec("deck", 0, CUBE, (float(xi[:, 0].mean()), 0.0, -DECK_T / 2), _quat(0.0),
                      (float(span[0]), float(span[1]), DECK_T), _RGBA["deck"])]
    d = 2.0 * p.bowl.r_max
    out += [MarkerSpec("bowls", i, CYLINDER, (float(x), float(y), BOWL_T / 2), _quat(0.0), (d, d, BOWL_T), _RGBA["bowls"])
            for i, (x, y) in enumerate(xi)]
    fh, fc, ch, cc = platform_boxes(p)

    def placed(centre: NDArray[np.float64]) -> tuple[float, float, float]:  # platform frame -> table frame
        x, y, z = (float(v) for v in centre)
        return (ux + c * x - s * y, uy + s * x + c * y, z)

    out.append(MarkerSpec("platform", 0, CUBE, placed(fc[0]), _quat(th), tuple(float(v) for v in 2 * fh[0]),  # type: ignore[arg-type]
                          _RGBA["platform"]))
    out += [MarkerSpec("cabinets", j, CUBE, placed(cc[j]), _quat(th), tuple(float(v) for v in 2 * ch[j]),  # type: ignore[arg-type]
                       _RGBA["cabinets"]) for j in range(p.n_cabinets)]
    b = xi if balls is None else balls
    pts = tuple((float(x), float(y), BALL_RADIUS) for x, y in b)
    out.append(MarkerSpec("balls", 0, SPHERE_LIST, (0.0, 0.0, 0.0), _quat(0.0), (2 * BALL_RADIUS,) * 3,
                          _RGBA["balls"], pts))
    return out


@dataclass(frozen=True, slots=True)
class ForecastView:
    """One impact forecast (a /ris/twin/forecast block) in the table frame, for display.

    Attributes:
        t: (m,) stamps (s); row 0 is the forecast's start t0, the last row the last step forecast
            (the first contact when it reached a lip).
        pose: (m, 3) platform [u_x, u_y, theta] (m, m, rad).
        balls: (m, n, 2) ball centres xi_i + r_i (table frame, m).
        offset: (m, n) max(|r_i|, |q_i|) of every ball (m, ``model.lip_offsets``).
        upper: (m, n) the upper bowl's lip is the nearer one (``LipOffsets.upper``).
        lip_offset: (m,) the block's ``lip_offset`` column (max over the balls, m).
        r_max: the lip radius (m).
        threshold: the forecast's contact rule, max(|r_i|, |q_i|) > r_max - margin_m (m; the twin's forecast
            ends at the first row within ``margin_m`` of a lip, the impact_forecast status' ``margin_m``).
    """

    t: NDArray[np.float64]
    pose: NDArray[np.float64]
    balls: NDArray[np.float64]
    offset: NDArray[np.float64]
    upper: NDArray[np.bool_]
    lip_offset: NDArray[np.float64]
    r_max: float
    threshold: float

    @property
    def t0(self) -> float:
        """The forecast's start stamp (s)."""
        return float(self.t[0])

    @property
    def past(self) -> NDArray[np.int64]:
        """(n,) the first row where each ball is past a lip (offset > r_max); -1: never."""
        hit = self.offset > self.r_max
        return np.where(hit.any(axis=0), np.argmax(hit, axis=0), -1).astype(np.int64)

    @property
    def contact(self) -> tuple[float, int, str] | None:
        """(lead time (s), 1-based bearing, ``lower``/``upper`` bowl) of the forecast impact (its last
        row, when the block's ``lip_offset`` there is > :attr:`threshold`), None when no ball reaches a lip."""
        if not self.lip_offset[-1] > self.threshold:
            return None
        i = int(np.argmax(self.offset[-1]))
        return float(self.t[-1] - self.t[0]), i + 1, "upper" if self.upper[-1, i] else "lower"

    def text(self) -> str:
        """``"impact in 1.23 s (bearing 3, upper bowl)"``, or ``""`` without a contact."""
        c = self.contact
        return "" if c is None else f"impact in {c[0]:.2f} s (bearing {c[1]}, {c[2]} bowl)"


def forecast_view(p: PlatformParams, cols: tuple[str, ...], data: NDArray[np.float64], *, margin_m: float = 0.0,
                  source: str = "forecast") -> ForecastView | None:
    """Decode a forecast block (columns ``t, u_x, u_y, theta, r_1x, r_1y, ..., r_nx, r_ny, lip_offset``).

    Args:
        p: the platform (n bearings, xi_i, r_max).
        cols: the block's columns; data: (m, c) rows.
        margin_m: the twin's warning margin (m): a last row past r_max - margin_m is the contact.
        source: named in errors.

    Returns:
        The forecast, or None for an empty block (no forecast).

    Raises:
        VizError: a column missing (the first one is named) or rows that are not (m, c).
    """
    n = p.n_bearings
    want = ("t", "u_x", "u_y", "theta", *(f"r_{i}{a}" for i in range(1, n + 1) for a in "xy"), "lip_offset")
    missing = [c for c in want if c not in cols]
    if missing:
        raise VizError(f"{source} columns", missing[0], f"missing; a forecast of {n} bearings has {', '.join(want)}")
    data = np.asarray(data, dtype=np.float64)
    if data.ndim != 2 or data.shape[1] != len(cols):
        raise VizError(f"{source} rows", data.shape, f"must be (m, {len(cols)})")
    if data.shape[0] == 0:
        return None
    ix = [cols.index(c) for c in want]
    t, pose, r = data[:, ix[0]], data[:, ix[1:4]], data[:, ix[4:4 + 2 * n]]
    xi = bearing_positions(p)
    states = np.zeros((t.size, 6 + 2 * n))
    states[:, 0:3], states[:, 6:] = pose, r
    lo = lip_offsets(states, xi)
    return ForecastView(t, pose, xi[None, :, :] + r.reshape(-1, n, 2), lo.offset, lo.upper, data[:, ix[-1]],
                        float(p.bowl.r_max), float(p.bowl.r_max) - float(margin_m))


def forecast_markers(p: PlatformParams, fv: ForecastView | None) -> list[MarkerSpec]:
    """The forecast as markers in the table frame: ns ``forecast``, one LINE_STRIP per ball (ids 0..n-1:
    its forecast centres, red from the first row past a lip) and a TEXT_VIEW_FACING (id n) "impact in
    1.23 s (bearing 3, upper bowl)" above the contact; DELETE of the text without a contact, of all
    n + 1 when ``fv`` is None (an empty forecast)."""
    n = p.n_bearings
    if fv is None:
        return [_deleted(i) for i in range(n + 1)]
    past = fv.past
    out = []
    for i in range(n):
        pts = tuple((float(x), float(y), BALL_RADIUS) for x, y in fv.balls[:, i, :])
        cols = tuple(_RGBA["past_lip"] if 0 <= past[i] <= k else _RGBA["forecast"] for k in range(len(pts)))
        out.append(MarkerSpec(FORECAST_NS, i, LINE_STRIP, (0.0, 0.0, 0.0), _quat(0.0), (FORECAST_LINE_W, 0.0, 0.0),
                              _RGBA["forecast"], pts, cols))
    text, c = fv.text(), fv.contact
    if c is None:
        out.append(_deleted(n))
    else:
        x, y = (float(v) for v in fv.balls[-1, c[1] - 1])
        out.append(MarkerSpec(FORECAST_NS, n, TEXT_VIEW_FACING, (x, y, FORECAST_TEXT_Z), _quat(0.0),
                              (0.0, 0.0, FORECAST_TEXT_H), _RGBA["past_lip"], text=text))
    return out


def _deleted(i: int) -> MarkerSpec:
    return MarkerSpec(FORECAST_NS, i, LINE_STRIP, (0.0, 0.0, 0.0), _quat(0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0),
                      action=DELETE)
