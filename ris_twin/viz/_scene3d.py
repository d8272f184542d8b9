"""The 3D part of the Rerun recording: table, bowls, balls, top frame and cabinets, measured ghost.

Entity tree (Z up, metres; ``world`` = strong floor)::

    world/table                      Transform3D: LVDT table displacement (d_x, d_y) per frame
    world/table/deck                 static Boxes3D: the bottom frame (a flat slab below the bowls)
    world/table/bowls                static LineStrips3D: lip circle r_max around every bowl centre xi_i
    world/table/balls                Points3D per frame: ball centres xi_i + r_i (table frame)
    world/table/trails               Points3D per frame: the last ``trail_s`` of ball positions
    world/table/impacts              Points3D at each impact: the ball that passed the lip
    world/table/orbits               static LineStrips3D: the whole path of every ball (any time cursor)
    world/table/platform_peak        static Transform3D + wireframe boxes: the platform at its largest |u|
    world/table/platform             Transform3D: the twin's (u_x, u_y, theta)
    world/table/platform/frame       static Boxes3D: the top frame
    world/table/platform/cabinets    static Boxes3D: N cabinets, W x D x H at their centres
    world/table/platform_measured    Transform3D: the measured pose (string pots), same geometry
                                     drawn as a wireframe ghost

Per-frame data are decimated to ``scene_rate_hz`` and sent columnar (``send_columns``), window by window.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import rerun as rr

from ris_twin.model import bearing_positions, cabinet_centres
from ris_twin.viz._series import time_column

if TYPE_CHECKING:
    from numpy.typing import NDArray

    from ris_twin.model import PlatformParams

__all__ = ["BALL_RADIUS", "CABINET_HEIGHT", "DECK_T", "TableAndBalls", "log_geometry", "log_impacts", "log_orbits", "log_peak_pose", "log_platform", "platform_boxes"]

CABINET_HEIGHT = 2.026
"""Cabinet height H (m), thesis Ch. 2 (W 0.70 x D 1.20 x H 2.026 m)."""
BALL_RADIUS = 0.025     # drawn radius of a ball (m)
FRAME_Z = 2 * BALL_RADIUS + 0.01   # underside of the top frame above the table deck (m)
FRAME_T = 0.08          # top-frame depth (m)
DECK_T = 0.05           # table slab thickness (m)
TWIN_COLOR = (70, 130, 220, 150)  # translucent: the bowls, balls and paths show through
MEASURED_COLOR = (255, 170, 40)
CABINET_COLOR = (150, 160, 175, 110)
TABLE_COLOR = (95, 95, 95)
BOWL_COLOR = (40, 200, 120)
BALL_COLOR = (230, 230, 240)
IMPACT_COLOR = (230, 40, 40)
ORBIT_COLOR = (120, 200, 255)
PEAK_COLOR = (235, 60, 60)


def _circle(c: NDArray[np.float64], r: float, n: int = 48) -> NDArray[np.float64]:
    a = np.linspace(0.0, 2 * np.pi, n + 1)
    return np.column_stack([c[0] + r * np.cos(a), c[1] + r * np.sin(a), np.full(n + 1, 0.002)])


def platform_boxes(p: PlatformParams) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64],
                                                NDArray[np.float64]]:
    """The top frame and cabinets as boxes in the platform frame (m): (frame half sizes (1, 3), frame
    centre (1, 3), cabinet half sizes (N, 3), cabinet centres (N, 3)); Rerun and the RViz markers draw these."""
    xi = bearing_positions(p)
    fx = p.n_cabinets * p.plank_spacing + 0.2
    fy = max(p.bearing_spacing + 0.2, p.cabinet_depth)
    frame = (np.array([[fx / 2, fy / 2, FRAME_T / 2]]), np.array([[float(xi[:, 0].mean()), 0.0, FRAME_Z + FRAME_T / 2]]))
    cc = cabinet_centres(p, mass_centre=False)
    half = np.tile([p.cabinet_width / 2, p.cabinet_depth / 2, CABINET_HEIGHT / 2], (p.n_cabinets, 1))
    centres = np.column_stack([cc, np.full(p.n_cabinets, FRAME_Z + FRAME_T + CABINET_HEIGHT / 2)])
    return frame[0], frame[1], half, centres


def log_geometry(rec: rr.RecordingStream, p: PlatformParams, *, measured: bool) -> None:
    """Static geometry: deck, bowl lips, top frame and cabinets (twin solid, measured as wireframe)."""
    rr.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True, recording=rec)
    xi = bearing_positions(p)
    span = np.ptp(xi, axis=0) + 0.5
    rr.log("world/table/deck", rr.Boxes3D(half_sizes=[[span[0] / 2, span[1] / 2, DECK_T / 2]],
                                          centers=[[float(xi[:, 0].mean()), 0.0, -DECK_T / 2]], colors=[TABLE_COLOR],
                                          fill_mode=rr.components.FillMode.Solid, labels=["shake table"], show_labels=False),
           static=True, recording=rec)
    rr.log("world/table/bowls", rr.LineStrips3D([_circle(c, p.bowl.r_max) for c in xi], colors=[BOWL_COLOR],
                                                radii=[0.004], labels=[f"bowl {i + 1}" for i in range(len(xi))],
                                                show_labels=False), static=True, recording=rec)
    fh, fc, ch, cc = platform_boxes(p)
    names = [f"cabinet {j + 1}" for j in range(p.n_cabinets)]
    rr.log("world/table/platform/frame", rr.Boxes3D(half_sizes=fh, centers=fc, colors=[TWIN_COLOR], fill_mode=rr.components.FillMode.Solid,
                                                    labels=["top frame (twin)"], show_labels=False),
           static=True, recording=rec)
    rr.log("world/table/platform/cabinets", rr.Boxes3D(half_sizes=ch, centers=cc, colors=[CABINET_COLOR],
                                                       fill_mode=rr.components.FillMode.Solid, labels=names, show_labels=False),
           static=True, recording=rec)
    if measured:
        rr.log("world/table/platform_measured/frame", rr.Boxes3D(half_sizes=fh, centers=fc, colors=[MEASURED_COLOR],
                                                                 fill_mode=rr.components.FillMode.MajorWireframe, radii=[0.006],
                                                                 labels=["top frame (measured)"], show_labels=False),
               static=True, recording=rec)
        rr.log("world/table/platform_measured/cabinets", rr.Boxes3D(half_sizes=ch, centers=cc, colors=[MEASURED_COLOR],
                                                                    fill_mode=rr.components.FillMode.MajorWireframe, radii=[0.006]),
               static=True, recording=rec)


def _time(t: NDArray[np.float64]) -> list[rr.TimeColumn]:
    return [time_column(t)]


class TableAndBalls:
    """Table translation and ball centres (with trails), sent window by window.

    The trail of a frame is the ``trail`` frames before it (the first frame repeated at the start),
    carried across windows, so the rows do not depend on where the windows fall.
    """

    def __init__(self, rec: rr.RecordingStream, trail: int) -> None:
        self.rec, self.trail = rec, max(0, int(trail))
        self._carry: NDArray[np.float64] | None = None  # the last `trail` frames (k <= trail, n, 3)
        self.frames = 0

    def add(self, t: NDArray[np.float64], d: NDArray[np.float64], balls: NDArray[np.float64] | None) -> None:
        """(F,) frame stamps (s), (F, 2) table displacement (m), (F, n, 2) ball centres or None."""
        f = t.shape[0]
        if f == 0:
            return
        rec = self.rec
        tr = np.column_stack([d, np.zeros(f)])
        rr.send_columns("world/table", _time(t), rr.Transform3D.columns(translation=tr), recording=rec)
        first = self.frames == 0
        self.frames += f
        if balls is None:
            return
        n = balls.shape[1]
        pos = np.concatenate([balls, np.full((f, n, 1), BALL_RADIUS)], axis=2)
        if first:
            rr.log("world/table/balls", rr.Points3D.from_fields(radii=[BALL_RADIUS], colors=[BALL_COLOR]), static=True,
                   recording=rec)
        rr.send_columns("world/table/balls", _time(t), rr.Points3D.columns(positions=pos), recording=rec)
        if self.trail == 0:
            return
        hist = pos if self._carry is None else np.concatenate([self._carry, pos])
        k0 = hist.shape[0] - f  # frames carried before this window
        idx = np.maximum(k0 + np.arange(f)[:, None] - np.arange(1, self.trail + 1)[None, :], 0)  # (F, K)
        tp = hist[idx].reshape(f, self.trail * n, 3)
        if first:
            rr.log("world/table/trails", rr.Points3D.from_fields(radii=[0.006], colors=[(120, 200, 255)]), static=True,
                   recording=rec)
        rr.send_columns("world/table/trails", _time(t), rr.Points3D.columns(positions=tp), recording=rec)
        self._carry = hist[-self.trail:].copy()


def log_orbits(rec: rr.RecordingStream, paths: NDArray[np.float64]) -> None:
    """The whole path of every ball (static, visible at any time cursor): ``paths`` (F, n, 2) ball
    centres in the table frame at the scene frames."""
    if paths.shape[0] < 2:  # noqa: PLR2004
        return
    n = paths.shape[1]
    strips = [np.column_stack([paths[:, i, :], np.full(paths.shape[0], 0.004)]) for i in range(n)]
    rr.log("world/table/orbits", rr.LineStrips3D(strips, colors=[ORBIT_COLOR], radii=[0.0015],
                                                 labels=[f"path of ball {i + 1}" for i in range(n)], show_labels=False),
           static=True, recording=rec)


def log_peak_pose(rec: rr.RecordingStream, p: PlatformParams, pose: NDArray[np.float64], label: str) -> None:
    """A red wireframe of the platform at its largest displacement (static): ``pose`` [u_x, u_y, theta]."""
    fh, fc, ch, cc = platform_boxes(p)
    half = float(pose[2]) / 2.0
    rr.log("world/table/platform_peak", rr.Transform3D(translation=[float(pose[0]), float(pose[1]), 0.0],
                                                       quaternion=[0.0, 0.0, np.sin(half), np.cos(half)]),
           static=True, recording=rec)
    rr.log("world/table/platform_peak/frame", rr.Boxes3D(half_sizes=fh, centers=fc, colors=[PEAK_COLOR], radii=[0.004],
                                                         fill_mode=rr.components.FillMode.MajorWireframe,
                                                         labels=[label], show_labels=True),
           static=True, recording=rec)
    rr.log("world/table/platform_peak/cabinets", rr.Boxes3D(half_sizes=ch, centers=cc, colors=[PEAK_COLOR], radii=[0.003],
                                                            fill_mode=rr.components.FillMode.MajorWireframe),
           static=True, recording=rec)


def log_platform(rec: rr.RecordingStream, entity: str, t: NDArray[np.float64], pose: NDArray[np.float64]) -> None:
    """A platform pose per frame: ``pose`` (F, 3) [u_x, u_y, theta] in the table frame -> Transform3D columns."""
    f = t.shape[0]
    half = pose[:, 2] / 2.0
    quat = np.column_stack([np.zeros(f), np.zeros(f), np.sin(half), np.cos(half)])
    tr = np.column_stack([pose[:, 0:2], np.zeros(f)])
    rr.send_columns(entity, _time(t), rr.Transform3D.columns(translation=tr, quaternion=quat), recording=rec)


def log_impacts(rec: rr.RecordingStream, t: NDArray[np.float64], pos: NDArray[np.float64], bearing: NDArray[np.int64]
                ) -> None:
    """Impact markers: (m,) stamps, (m, 2) ball centres (table frame), (m,) 1-based bearings."""
    if t.size == 0:
        return
    p3 = np.column_stack([pos, np.full(t.size, BALL_RADIUS)])
    rr.log("world/table/impacts", rr.Points3D.from_fields(radii=[BALL_RADIUS * 1.8], colors=[IMPACT_COLOR],
                                                          show_labels=True), static=True, recording=rec)
    rr.send_columns("world/table/impacts", _time(t),
                    rr.Points3D.columns(positions=p3[:, None, :], labels=[f"impact, bearing {b}" for b in bearing]),
                    recording=rec)
