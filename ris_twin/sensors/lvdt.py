"""The shake-table LVDT: table displacement along the loading axis (Ch. 2.2.5, 2.3)."""
from __future__ import annotations

from typing import TYPE_CHECKING

from ris_twin.sensors._frames import check_array
from ris_twin.sensors._noise import add_noise

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import ArrayLike, NDArray

__all__ = ["lvdt"]


def lvdt(u_g_long: ArrayLike, noise_std: float = 0.0,
         rng: np.random.Generator | int | None = None) -> NDArray[np.float64]:
    """LVDT reading: the table displacement relative to the strong floor along e_L.

    Args:
        u_g_long: (k,) table displacement along the loading axis (m).
        noise_std: standard deviation of additive white Gaussian noise (m), >= 0.
        rng: Generator or integer seed; required when noise_std > 0.

    Returns:
        (k,) reading (m).

    Raises:
        SensorError: bad array, bad noise_std, or noise without an rng.
    """
    return add_noise("lvdt", check_array("u_g_long", u_g_long, (None,)), noise_std, rng)
