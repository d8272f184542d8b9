"""ROS messages of the twin's outputs: one function per topic, fed from an OutputBlock row.

Pure message assembly (no physics): values are copied from the engine's output; the ball centres are
the bowl centres xi_i plus the ball displacements r_i (the contract's definition).
"""
from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Pose, PoseArray, PoseStamped
from sensor_msgs.msg import JointState

from ris_twin.nodes._qos import ns_from_seconds, stamp_from_seconds

if TYPE_CHECKING:
    from numpy.typing import NDArray

    from ris_twin.twin import AlarmEvent

__all__ = ["RESIDUAL_NAMES", "alarm_array", "balls", "cabinet_accel", "joint_state", "log_alarm", "pose_stamped", "state"]

RESIDUAL_NAMES = ("u_long", "u_trans", "theta", "a_long", "a_trans")
HARDWARE_ID = "ris_twin"


def _header(msg: object, t: float, frame: str) -> None:
    msg.header.stamp = stamp_from_seconds(t)  # type: ignore[attr-defined]
    msg.header.frame_id = frame  # type: ignore[attr-defined]


def _set_pose(pose: Pose, x: float, y: float, theta: float) -> None:
    pose.position.x, pose.position.y, pose.position.z = float(x), float(y), 0.0
    pose.orientation.z, pose.orientation.w = math.sin(theta / 2.0), math.cos(theta / 2.0)
    pose.orientation.x = pose.orientation.y = 0.0


def joint_state(t: float, frame: str, names: Sequence[str], position: Iterable[float],
                velocity: Iterable[float] | None = None) -> JointState:
    """A JointState of named values (positions, optional rates)."""
    msg = JointState()
    _header(msg, t, frame)
    msg.name = list(names)
    msg.position = [float(v) for v in position]
    if velocity is not None:
        msg.velocity = [float(v) for v in velocity]
    return msg


def state(t: float, frame: str, names: Sequence[str], y: NDArray[np.float64]) -> JointState:
    """/ris/twin/state: u_x, u_y, theta, r_1x, ...; velocity du_x, du_y, dtheta (balls: NaN, not states)."""
    pos_names = [*names[:3], *names[6:]]
    pos = np.concatenate([y[:3], y[6:]])
    vel = np.concatenate([y[3:6], np.full(y.shape[0] - 6, np.nan)])
    return joint_state(t, frame, pos_names, pos, vel)


def pose_stamped(t: float, frame: str, u: NDArray[np.float64]) -> PoseStamped:
    """A planar pose [u_x, u_y, theta] as PoseStamped (rotation about z)."""
    msg = PoseStamped()
    _header(msg, t, frame)
    _set_pose(msg.pose, u[0], u[1], u[2])
    return msg


def balls(t: float, frame: str, xi: NDArray[np.float64], y: NDArray[np.float64]) -> PoseArray:
    """/ris/twin/balls: ball centres xi_i + r_i (n poses, identity orientation)."""
    msg = PoseArray()
    _header(msg, t, frame)
    r = y[6:].reshape(-1, 2)
    out = []
    for (x0, y0), (rx, ry) in zip(xi, r):
        p = Pose()
        _set_pose(p, x0 + rx, y0 + ry, 0.0)
        out.append(p)
    msg.poses = out
    return msg


def cabinet_accel(t: float, frame: str, acc: NDArray[np.float64], gravity: float) -> JointState:
    """/ris/twin/cabinet_accel: a_jx, a_jy (m/s^2) and a_j_g = |a_j| / g per cabinet."""
    names: list[str] = []
    vals: list[float] = []
    for j, (ax, ay) in enumerate(acc, start=1):
        names += [f"a_{j}x", f"a_{j}y", f"a_{j}_g"]
        vals += [ax, ay, math.hypot(ax, ay) / gravity]
    return joint_state(t, frame, names, vals)


def _status(ev: AlarmEvent) -> DiagnosticStatus:
    st = DiagnosticStatus()
    st.level = bytes([int(ev.level)])
    st.name = f"ris_twin/{ev.kind}"
    st.message = ev.message
    st.hardware_id = HARDWARE_ID
    stamp = "" if not math.isfinite(ev.stamp) else repr(float(ev.stamp))
    stamp_ns = "" if not math.isfinite(ev.stamp) else str(ns_from_seconds(ev.stamp))
    kv = [KeyValue(key="stamp", value=stamp), KeyValue(key="stamp_ns", value=stamp_ns)]
    kv += [KeyValue(key=str(k), value=str(v)) for k, v in ev.values.items() if k not in ("stamp", "stamp_ns")]
    st.values = kv
    return st


def alarm_array(t: float, status: dict[str, AlarmEvent], run_id: str = "") -> DiagnosticArray:
    """/ris/twin/alarms: one DiagnosticStatus per kind ('ris_twin/<kind>'), stamped ``t``; each names
    the run (KeyValue ``run_id``), so that a listener keeps only its own run's alarms."""
    msg = DiagnosticArray()
    msg.header.stamp = stamp_from_seconds(t) if math.isfinite(t) else stamp_from_seconds(0.0)
    out = []
    for ev in status.values():
        st = _status(ev)
        st.values = [*st.values, KeyValue(key="run_id", value=run_id)]
        out.append(st)
    msg.status = out
    return msg


def log_alarm(logger: Any, ev: AlarmEvent) -> None:
    """One alarm transition in the node's log: WARN for a raised level, INFO for OK."""
    text = f"alarm {ev.kind} level {ev.level} at t = {ev.stamp:.6f} s: {ev.message}"
    if ev.level:  # two calls: rclpy's logger keeps one severity per call site
        logger.warning(text)
    else:
        logger.info(text)
