"""Twin and alarm configuration: frozen, validated records (thesis Ch. 5.5.2 performance criteria)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from ris_twin.model import ACCEL_POINTS, PlatformParams
from ris_twin.sensors import SensorPolarity, StringPotLayout
from ris_twin.twin.errors import TwinError

__all__ = ["AlarmConfig", "TwinConfig"]


def _positive(cls: str, name: str, value: Any, *, upper: float = math.inf, zero_ok: bool = False) -> None:
    ok = (isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
          and (value >= 0 if zero_ok else value > 0) and value <= upper)
    if not ok:
        low = "[0" if zero_ok else "(0"
        raise TwinError(f"{cls}.{name}", value, f"must be a finite number in {low}, {upper}]")


@dataclass(frozen=True, slots=True)
class AlarmConfig:
    """Alarm thresholds and latching.

    Args:
        margin_fraction: displacement-margin warning at this fraction of ``capacity_m``.
        capacity_m: d_max capacity, 2 r_max = 0.18 m (thesis 5.5.2, eq 5.8) (m).
        accel_levels_g: (operational, allowable, impact load) cabinet total acceleration limits
            (eq 5.7): 0.25 g, 0.30 g, 0.33 g (thesis 5.5.2), strictly increasing (g).
        accel_point: where the acceleration alarm evaluates eq 5.6 on each cabinet: ``centroid``
            (default; the thesis' a_max, "the X_t-Y_t position of the j th cabinet's centroid", the
            point its 0.25/0.30/0.33 g criteria are stated for) or ``mass_centre`` (centroid + e).
            The twin block's a_jx, a_jy are at the centroid either way (``model.ACCEL_POINTS``).
        hysteresis: relative; an alarm clears below (1 - hysteresis) x its threshold ...
        clear_after_s: ... once it has stayed below for this long, by sample stamps (s).
        measured_spike_g: measured platform acceleration spike threshold (impacts are spikes) (g).
        gap_factor: a stamp step above gap_factor x sample_dt is a gap (bridged by interpolation).
        max_gap_s: a gap longer than this is not bridged: the twin restarts from rest at the
            sample after it (health ERROR) (s).
        overrun_min_s: an overrun is a block that took longer than its span or this, whichever is
            larger (s). A block of a few samples has a fixed cost (~0.3-1 ms) larger than its span
            without the twin falling behind; 20 ms is the latency budget (p99 target).

    Raises:
        TwinError: a value outside its range, naming the field.
    """

    margin_fraction: float = 0.8
    capacity_m: float = 0.18
    accel_levels_g: tuple[float, float, float] = (0.25, 0.30, 0.33)
    accel_point: str = "centroid"
    hysteresis: float = 0.05
    clear_after_s: float = 0.5
    measured_spike_g: float = 0.6
    gap_factor: float = 1.5
    max_gap_s: float = 5.0
    overrun_min_s: float = 0.02

    def __post_init__(self) -> None:
        c = "AlarmConfig"
        _positive(c, "margin_fraction", self.margin_fraction, upper=1.0)
        _positive(c, "capacity_m", self.capacity_m, upper=10.0)
        _positive(c, "hysteresis", self.hysteresis, upper=0.99, zero_ok=True)
        _positive(c, "clear_after_s", self.clear_after_s, upper=3600.0, zero_ok=True)
        _positive(c, "measured_spike_g", self.measured_spike_g, upper=1000.0)
        _positive(c, "max_gap_s", self.max_gap_s, upper=3600.0)
        _positive(c, "overrun_min_s", self.overrun_min_s, upper=60.0, zero_ok=True)
        g = self.gap_factor
        if not (isinstance(g, (int, float)) and not isinstance(g, bool) and math.isfinite(g) and 1.0 < g <= 100.0):
            raise TwinError(f"{c}.gap_factor", g, "must be a finite number in (1, 100]")
        try:
            levels = tuple(float(x) for x in self.accel_levels_g)
        except (TypeError, ValueError):
            raise TwinError(f"{c}.accel_levels_g", self.accel_levels_g, "must be three numbers (g)") from None
        if (len(levels) != 3 or not all(math.isfinite(x) and x > 0 for x in levels)  # noqa: PLR2004
                or not levels[0] < levels[1] < levels[2]):
            raise TwinError(f"{c}.accel_levels_g", self.accel_levels_g,
                            "must be three finite, strictly increasing levels > 0 g (operational, allowable, impact)")
        object.__setattr__(self, "accel_levels_g", levels)
        if not isinstance(self.accel_point, str) or self.accel_point not in ACCEL_POINTS:
            raise TwinError(f"{c}.accel_point", self.accel_point, f"must be one of {', '.join(ACCEL_POINTS)}")


@dataclass(frozen=True, slots=True)
class TwinConfig:
    """What the twin engine needs.

    Args:
        params: the platform model.
        sample_dt: the input sample interval = the integration step (s), in (0, 0.05].
        direction_deg: loading direction (0 = front-to-back = Y_t, 90 = side-to-side = X_t); sets the
            longitudinal/transverse axes of the residual.
        alarms: alarm thresholds.
        layout: string-pot layout; with it and string-pot samples the twin computes the measured pose.
        polarity: platform accelerometer channel signs the streams were recorded with (default +1).

    Raises:
        TwinError: a bad field, or a layout whose direction differs from ``direction_deg``.
    """

    params: PlatformParams
    sample_dt: float
    direction_deg: float = 90.0
    alarms: AlarmConfig = field(default_factory=AlarmConfig)
    layout: StringPotLayout | None = None
    polarity: SensorPolarity | None = None

    def __post_init__(self) -> None:
        c = "TwinConfig"
        if not isinstance(self.params, PlatformParams):
            raise TwinError(f"{c}.params", type(self.params).__name__, "must be a PlatformParams")
        _positive(c, "sample_dt", self.sample_dt, upper=0.05)
        d = self.direction_deg
        if isinstance(d, bool) or not isinstance(d, (int, float)) or not math.isfinite(d):
            raise TwinError(f"{c}.direction_deg", d, "must be a finite angle in degrees")
        if not isinstance(self.alarms, AlarmConfig):
            raise TwinError(f"{c}.alarms", type(self.alarms).__name__, "must be an AlarmConfig")
        if self.layout is not None:
            if not isinstance(self.layout, StringPotLayout):
                raise TwinError(f"{c}.layout", type(self.layout).__name__, "must be a StringPotLayout or None")
            diff = (self.layout.direction_deg - float(d) + 180.0) % 360.0 - 180.0
            if abs(diff) > 1e-9:  # noqa: PLR2004
                raise TwinError(f"{c}.layout.direction_deg", self.layout.direction_deg,
                                f"must equal TwinConfig.direction_deg = {d}")
        if self.polarity is not None and not isinstance(self.polarity, SensorPolarity):
            raise TwinError(f"{c}.polarity", type(self.polarity).__name__, "must be a SensorPolarity or None")
        object.__setattr__(self, "sample_dt", float(self.sample_dt))
        object.__setattr__(self, "direction_deg", float(d))
