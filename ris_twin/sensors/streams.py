"""Synthetic DAQ streams from a model trajectory: LVDT, table accelerometer, string pots and the
two platform accelerometers, with reproducible sensor noise (Ch. 2.2.5, 2.3)."""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING

import numpy as np

from ris_twin.sensors._frames import check_array, check_same_length
from ris_twin.sensors._noise import add_noise
from ris_twin.sensors.accelerometer import SensorPolarity, platform_accelerometers
from ris_twin.sensors.errors import SensorError
from ris_twin.sensors.string_pot import string_pot_lengths

if TYPE_CHECKING:
    from collections.abc import Iterator

    from numpy.typing import ArrayLike, NDArray

    from ris_twin.sensors.layout import StringPotLayout

__all__ = ["SensorNoise", "SensorStreams", "synthetic_streams"]


@dataclass(frozen=True, slots=True)
class SensorNoise:
    """Standard deviations of additive white Gaussian sensor noise and the seed that draws it.

    Args:
        lvdt_std: LVDT noise (m), >= 0.
        string_pot_std: noise on each string-pot channel (m), >= 0.
        accel_std: noise on the table and platform accelerometer channels (m/s^2), >= 0.
        seed: integer >= 0; each sensor draws from its own child of ``SeedSequence(seed)``, so
            switching one sensor's noise on or off leaves the others' noise unchanged.

    Raises:
        SensorError: a negative or non-finite std, or a bad seed.
    """

    lvdt_std: float = 0.0
    string_pot_std: float = 0.0
    accel_std: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("lvdt_std", "string_pot_std", "accel_std"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
                raise SensorError(f"SensorNoise.{name}", value, "must be a finite number >= 0")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise SensorError("SensorNoise.seed", self.seed, "must be an integer >= 0")


@dataclass(frozen=True, slots=True)
class SensorStreams:
    """What the DAQ records, one row per sample (read-only arrays; also readable as a mapping).

    Attributes:
        t: (k,) acquisition time (s).
        lvdt: (k,) table displacement along the loading axis e_L (m).
        table_accel: (k,) total table acceleration along e_L (m/s^2).
        string_pots: (k, 3) length changes dl_1, dl_2, dl_3 from the initial lengths (m), i.e. after
            the DAQ's initial-offset removal for a test that starts at rest at zero displacement.
        platform_accel: (k, 4) platform accelerometer channels in ``CHANNELS`` order (m/s^2).
    """

    t: NDArray[np.float64]
    lvdt: NDArray[np.float64]
    table_accel: NDArray[np.float64]
    string_pots: NDArray[np.float64]
    platform_accel: NDArray[np.float64]

    def __post_init__(self) -> None:
        for f in fields(self):
            arr = np.array(getattr(self, f.name), dtype=np.float64)
            arr.flags.writeable = False
            object.__setattr__(self, f.name, arr)

    def keys(self) -> tuple[str, ...]:
        """Stream names in field order."""
        return tuple(f.name for f in fields(self))

    def __getitem__(self, name: str) -> NDArray[np.float64]:
        if name not in self.keys():
            raise SensorError("SensorStreams key", name, f"must be one of {list(self.keys())}")
        return getattr(self, name)  # type: ignore[no-any-return]

    def __iter__(self) -> Iterator[str]:
        return iter(self.keys())

    def __len__(self) -> int:
        return len(self.t)


def synthetic_streams(
    layout: StringPotLayout,
    *,
    t: ArrayLike,
    u: ArrayLike,
    theta: ArrayLike,
    theta_dot: ArrayLike,
    u_ddot: ArrayLike,
    theta_ddot: ArrayLike,
    u_g: ArrayLike,
    ag: ArrayLike,
    accel_positions: ArrayLike,
    polarity: SensorPolarity | None = None,
    noise: SensorNoise | None = None,
) -> SensorStreams:
    """Sensor readings a model run would have produced.

    Args:
        layout: string-pot geometry; its ``direction_deg`` is the loading axis e_L.
        t: (k,) time (s).
        u: (k, 2) platform translation relative to the table (m). theta: (k,) rotation (rad).
        theta_dot: (k,) (rad/s). u_ddot: (k, 2) relative acceleration (m/s^2).
        theta_ddot: (k,) (rad/s^2).
        u_g: (k, 2) table displacement relative to the floor (m). ag: (k, 2) table acceleration (m/s^2).
        accel_positions: (2, 2) top-frame coordinates of the two platform accelerometers (m),
            e.g. ``accelerometer_positions('single')``.
        polarity: accelerometer channel signs; default all +1.
        noise: sensor noise; default none.

    Returns:
        The streams; the same inputs and seed give the same streams.

    Raises:
        SensorError: bad arrays (naming the argument) or lengths that differ.
    """
    noise = noise or SensorNoise()
    tt = check_array("t", t, (None,))
    ug = check_array("u_g", u_g, (None, 2))
    a_g = check_array("ag", ag, (None, 2))
    u_a = check_array("u", u, (None, 2))
    check_same_length(t=tt, u=u_a, u_g=ug, ag=a_g)
    e_l, _ = layout.axes
    rngs = [np.random.default_rng(s) for s in np.random.SeedSequence(noise.seed).spawn(4)]
    dl = string_pot_lengths(layout, u_a, theta, ug) - layout.initial_lengths
    acc = platform_accelerometers(u_ddot, theta, theta_dot, theta_ddot, a_g, accel_positions,
                                  layout.direction_deg, polarity)
    return SensorStreams(
        t=tt,
        lvdt=add_noise("lvdt", ug @ e_l, noise.lvdt_std, rngs[0]),
        table_accel=add_noise("table_accel", a_g @ e_l, noise.accel_std, rngs[1]),
        string_pots=add_noise("string_pots", dl, noise.string_pot_std, rngs[2]),
        platform_accel=add_noise("platform_accel", acc, noise.accel_std, rngs[3]),
    )
