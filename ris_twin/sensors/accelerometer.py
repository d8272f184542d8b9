"""Platform accelerometers (Ch. 2.2.5) and the averaging of parallel channels (Ch. 2.3).

Two triaxial accelerometers sit on opposite corners of the top frame, on the centre lines of the
outer planks. Their horizontal axes turn with the platform: "longitudinal" is the loading direction
e_L and "transverse" is e_T = R(+90 deg) e_L at theta = 0. They read total (absolute) acceleration.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ris_twin.sensors._frames import check_array, check_same_length, loading_axes, perp, rotate
from ris_twin.sensors._frames import direction_deg as _direction
from ris_twin.sensors.errors import SensorError

if TYPE_CHECKING:
    from numpy.typing import ArrayLike, NDArray

__all__ = [
    "CHANNELS",
    "SensorPolarity",
    "accelerometer_positions",
    "average_platform_acceleration",
    "platform_accelerometers",
]

#: Column order of the platform accelerometer channels.
CHANNELS: tuple[str, str, str, str] = ("accel_1_long", "accel_1_trans", "accel_2_long", "accel_2_trans")

#: Outer-plank centre lines (|x| in top-frame X_t, m): l_x / 2 (single) and l_x (ganged), l_x = 0.75 m.
_OUTER_PLANK_X = {"single": 0.375, "ganged": 0.750}
#: Assumed distance of the sensors from O along the planks (m): 50 mm in from the 600 mm frame end.
_CORNER_Y = 0.550


@dataclass(frozen=True, slots=True)
class SensorPolarity:
    """Mounting polarity (+1 or -1) of each platform accelerometer channel, in ``CHANNELS`` order.

    A channel mounted reversed reads the negative of its nominal axis. The thesis (Ch. 2.3) averages
    a_long = (a_9 - a_12)/2, i.e. one longitudinal channel reversed: ``SensorPolarity((1, 1, -1, 1))``.

    Raises:
        SensorError: not four entries, or an entry not +1 / -1.
    """

    accel: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)

    def __post_init__(self) -> None:
        try:
            values = tuple(float(p) for p in self.accel)
        except (TypeError, ValueError):
            raise SensorError("SensorPolarity.accel", self.accel, "must be four signs (+1 or -1)") from None
        if len(values) != len(CHANNELS) or any(p not in (1.0, -1.0) for p in values):
            raise SensorError("SensorPolarity.accel", self.accel, "must be four signs (+1 or -1)")
        object.__setattr__(self, "accel", values)

    @property
    def array(self) -> NDArray[np.float64]:
        """(4,) signs."""
        return np.array(self.accel, dtype=np.float64)


def accelerometer_positions(config: str) -> NDArray[np.float64]:
    """Top-frame coordinates (2, 2) of the two bottom accelerometers for a thesis configuration.

    Sensor 1 at (-x_p, -y_c), sensor 2 at (+x_p, +y_c): opposite corners, on the outer-plank centre
    lines x_p (0.375 m single, 0.75 m ganged); y_c = 0.55 m is assumed (Fig. 2.7 has no dimensions).

    Raises:
        SensorError: unknown config.
    """
    if config not in _OUTER_PLANK_X:
        raise SensorError("config", config, f"must be one of {sorted(_OUTER_PLANK_X)}")
    x = _OUTER_PLANK_X[config]
    return np.array([[-x, -_CORNER_Y], [x, _CORNER_Y]])


def platform_accelerometers(
    u_ddot: ArrayLike,
    theta: ArrayLike,
    theta_dot: ArrayLike,
    theta_ddot: ArrayLike,
    ag: ArrayLike,
    positions: ArrayLike,
    direction_deg: float | str,
    polarity: SensorPolarity | None = None,
) -> NDArray[np.float64]:
    """Readings of the two platform accelerometers (rigid top frame).

    The total acceleration of the platform point rho is
    a = a_g + u_ddot + theta_ddot R(theta) J rho - theta_dot^2 R(theta) rho (J = +90 deg rotation);
    sensor axes are R(theta) e_L and R(theta) e_T, so the reading is [e_L, e_T] . (R^T (a_g + u_ddot)
    + theta_ddot J rho - theta_dot^2 rho), times the channel polarity.

    Args:
        u_ddot: (k, 2) platform acceleration relative to the table, table axes (m/s^2).
        theta: (k,) rotation (rad). theta_dot: (k,) (rad/s). theta_ddot: (k,) (rad/s^2).
        ag: (k, 2) total table acceleration, world axes (m/s^2).
        positions: (2, 2) top-frame coordinates of sensors 1 and 2 (m).
        direction_deg: loading direction (deg or name) defining the longitudinal axis.
        polarity: channel signs; default all +1.

    Returns:
        (k, 4) channels in ``CHANNELS`` order (m/s^2).

    Raises:
        SensorError: bad shapes or values, naming the argument.
    """
    udd = check_array("u_ddot", u_ddot, (None, 2))
    th = check_array("theta", theta, (None,))
    thd = check_array("theta_dot", theta_dot, (None,))
    thdd = check_array("theta_ddot", theta_ddot, (None,))
    a_g = check_array("ag", ag, (None, 2))
    pos = check_array("positions", positions, (2, 2))
    check_same_length(u_ddot=udd, theta=th, theta_dot=thd, theta_ddot=thdd, ag=a_g)
    e_l, e_t = loading_axes(_direction(direction_deg, "direction_deg"))
    sign = (polarity or SensorPolarity()).array
    a_body_o = rotate(-th, a_g + udd)  # R^T (a_g + u_ddot): translation of O in platform axes
    out = np.empty((len(th), 4))
    for j in range(2):
        rho = pos[j]
        a = a_body_o + thdd[:, None] * perp(rho)[None, :] - (thd * thd)[:, None] * rho[None, :]
        out[:, 2 * j] = a @ e_l
        out[:, 2 * j + 1] = a @ e_t
    return out * sign


def average_platform_acceleration(
    channels: ArrayLike, polarity: SensorPolarity | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Longitudinal and transverse platform acceleration as in Ch. 2.3.

    Undoes each channel's polarity and averages the two parallel channels,
    a_long = (p_1 a_1L + p_2 a_2L)/2, a_trans = (p_1 a_1T + p_2 a_2T)/2. For sensors at opposite
    corners (rho_2 = -rho_1) the rotational terms cancel and this is the acceleration of O in
    platform axes.

    Args:
        channels: (k, 4) readings in ``CHANNELS`` order (m/s^2).
        polarity: the signs the channels were recorded with; default all +1.

    Returns:
        (a_long (k,), a_trans (k,)) in m/s^2.

    Raises:
        SensorError: bad shape or non-finite values.
    """
    ch = check_array("channels", channels, (None, 4)) * (polarity or SensorPolarity()).array
    return 0.5 * (ch[:, 0] + ch[:, 2]), 0.5 * (ch[:, 1] + ch[:, 3])
