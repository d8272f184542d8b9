"""Private helpers: loading-direction axes, rotations and array checks shared by the sensor models."""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ris_twin.sensors.errors import SensorError

if TYPE_CHECKING:
    from numpy.typing import ArrayLike, NDArray

DIRECTIONS: dict[str, float] = {"front-to-back": 0.0, "side-to-side": 90.0}


def direction_deg(direction: str | float, field: str = "direction") -> float:
    """Loading direction in degrees from a name or a number.

    0 deg = front-to-back = along Y_t, 90 deg = side-to-side = along X_t (DESIGN.md).

    Raises:
        SensorError: unknown name or a non-finite number.
    """
    if isinstance(direction, str):
        if direction not in DIRECTIONS:
            raise SensorError(field, direction, f"must be one of {sorted(DIRECTIONS)} or degrees")
        return DIRECTIONS[direction]
    if isinstance(direction, bool) or not isinstance(direction, (int, float)):
        raise SensorError(field, direction, "must be a direction name or a number of degrees")
    value = float(direction)
    if not math.isfinite(value):
        raise SensorError(field, direction, "must be finite")
    return value


def loading_axes(deg: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Unit vectors (e_L, e_T) in table axes (X_t, Y_t) for a loading direction in degrees.

    e_L = (sin phi, cos phi) is the loading (longitudinal) axis; e_T = R(+90 deg) e_L, so
    (e_L, e_T, up) is right-handed and a counterclockwise theta turns e_L towards e_T.
    """
    phi = math.radians(deg)
    e_l = np.array([math.sin(phi), math.cos(phi)])
    e_t = np.array([-e_l[1], e_l[0]])
    return e_l, e_t


def rotate(theta: NDArray[np.float64], rho: NDArray[np.float64]) -> NDArray[np.float64]:
    """R(theta) rho for theta (k,) and rho (2,) or (k, 2); returns (k, 2)."""
    c, s = np.cos(theta), np.sin(theta)
    x, y = rho[..., 0], rho[..., 1]
    return np.stack([c * x - s * y, s * x + c * y], axis=-1)


def perp(v: NDArray[np.float64]) -> NDArray[np.float64]:
    """J v with J the +90 deg rotation: (x, y) -> (-y, x); any leading shape."""
    return np.stack([-v[..., 1], v[..., 0]], axis=-1)


def check_array(name: str, value: ArrayLike, shape: tuple[int | None, ...]) -> NDArray[np.float64]:
    """A finite float64 array of the given shape (None = any length).

    Raises:
        SensorError: wrong number of dimensions, wrong length, or non-finite entries.
    """
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise SensorError(name, value, "must be a numeric array") from None
    want = "(" + ", ".join("k" if n is None else str(n) for n in shape) + ")"
    if arr.ndim != len(shape) or any(n is not None and a != n for a, n in zip(arr.shape, shape)):
        raise SensorError(f"{name}.shape", arr.shape, f"must be {want}")
    if not np.all(np.isfinite(arr)):
        bad = int(np.flatnonzero(~np.isfinite(arr.reshape(-1)))[0])
        raise SensorError(name, arr.shape, f"must be finite (first bad flat index {bad})")
    return arr


def check_same_length(**arrays: NDArray[np.float64]) -> int:
    """The common first dimension k of the arrays.

    Raises:
        SensorError: naming the first array whose length differs.
    """
    names = list(arrays)
    k = arrays[names[0]].shape[0]
    for name in names[1:]:
        if arrays[name].shape[0] != k:
            raise SensorError(f"{name}.shape[0]", arrays[name].shape[0], f"must equal {names[0]}.shape[0] = {k}")
    return k
