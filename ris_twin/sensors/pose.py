"""Measured platform pose from the DAQ channels: LVDT plus string-pot length changes (Ch. 2.3)."""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ris_twin.sensors._frames import check_array, check_same_length
from ris_twin.sensors.string_pot import pose_from_string_pots, pose_from_string_pots_approx

if TYPE_CHECKING:
    from numpy.typing import ArrayLike, NDArray

    from ris_twin.sensors.layout import StringPotLayout

__all__ = ["measured_pose"]


def measured_pose(
    layout: StringPotLayout, delta_l: ArrayLike, lvdt: ArrayLike, *, exact: bool = True,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Platform pose (the ``platform_measured`` frame) from what the DAQ records.

    The table is uniaxial, so u_g = lvdt * e_L. ``exact=True`` solves the string-pot kinematics
    (``pose_from_string_pots``); ``exact=False`` uses the thesis' eqs 2.1-2.4.

    Args:
        layout: string-pot geometry.
        delta_l: (k, 3) string length changes from the initial lengths (m).
        lvdt: (k,) table displacement along e_L (m).
        exact: solve exactly (default) or use the small-angle approximation.

    Returns:
        (u (k, 2) in m, table axes; theta (k,) in rad).

    Raises:
        SensorError: bad arrays or lengths no pose reproduces.
    """
    dl = check_array("delta_l", delta_l, (None, 3))
    d = check_array("lvdt", lvdt, (None,))
    check_same_length(delta_l=dl, lvdt=d)
    e_l, e_t = layout.axes
    if exact:
        return pose_from_string_pots(layout, dl + layout.initial_lengths, d[:, None] * e_l[None, :])
    u_long, v, theta = pose_from_string_pots_approx(layout, dl, d)
    return u_long[:, None] * e_l + v[:, None] * e_t, theta
