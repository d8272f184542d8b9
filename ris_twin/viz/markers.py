"""The scene as RViz/Foxglove markers (visualization_msgs/Marker fields, no ROS import): deck, bowls
with their lip radius, top frame, cabinets and balls, in the table frame, from the same geometry as
the Rerun scene (:func:`ris_twin.viz._scene3d.platform_boxes`).

:func:`scene_markers` returns plain :class:`MarkerSpec` records; the viewer node copies them into a
``visualization_msgs/msg/MarkerArray`` (and tests read them back from a bag).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ris_twin.model import bearing_positions
from ris_twin.viz._scene3d import BALL_RADIUS, DECK_T, platform_boxes

if TYPE_CHECKING:
    from numpy.typing import NDArray

    from ris_twin.model import PlatformParams

__all__ = ["CUBE", "CYLINDER", "SPHERE_LIST", "MarkerSpec", "marker_count", "scene_markers"]

CUBE, CYLINDER, SPHERE_LIST = 1, 3, 7
"""visualization_msgs/Marker type constants used here."""
BOWL_T = 0.004
"""Drawn thickness of a bowl disc (m)."""
_RGBA = {"deck": (0.37, 0.37, 0.37, 1.0), "bowls": (0.16, 0.78, 0.47, 0.6), "platform": (0.27, 0.51, 0.86, 0.6),
         "cabinets": (0.59, 0.63, 0.69, 0.45), "balls": (0.9, 0.9, 0.94, 1.0)}


@dataclass(frozen=True, slots=True)
class MarkerSpec:
    """One marker: namespace, id, type; pose (position (3,) m, quaternion (x, y, z, w)); scale (3,) (m:
    a CUBE's edge lengths, a CYLINDER's diameters and height, a SPHERE_LIST's sphere diameter);
    colour RGBA in [0, 1]; points (SPHERE_LIST centres, m)."""

    ns: str
    id: int
    type: int
    position: tuple[float, float, float]
    orientation: tuple[float, float, float, float]
    scale: tuple[float, float, float]
    color: tuple[float, float, float, float]
    points: tuple[tuple[float, float, float], ...] = ()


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
