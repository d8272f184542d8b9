"""The one-line live status of ``ris-twin live`` (no ROS): test time, the largest bearing
displacement and its margin to the lip, the cabinet acceleration, alarms, samples/s, drops, and
progress with an ETA when the run's length is known (``--rate max``, replays).

:class:`LiveStatus` is fed the twin's rows as they arrive (:meth:`LiveStatus.add`); :meth:`LiveStatus.line`
gives the line for the rows since the previous line (the peaks of that interval) and starts a new
interval. Writing it (``\\r`` in place on a TTY, plain lines every few seconds otherwise) is the CLI's.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from ris_twin.model import LipOffsets, bearing_kinematics, bearing_positions

if TYPE_CHECKING:
    from numpy.typing import NDArray

    from ris_twin.model import PlatformParams

__all__ = ["LiveStatus"]


def _clock(seconds: float) -> str:
    s = max(0, round(seconds))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}:{s % 60:02d}"  # noqa: PLR2004


class LiveStatus:
    """Running figures of the twin's output stream.

    Args:
        params: the platform (bearings, r_max, g).
        rate_hz: the sample rate (gaps in the stamps are counted as dropped samples).
        total_s: the run's length in sample time (s), for progress and ETA; None if unknown.
    """

    def __init__(self, params: PlatformParams, rate_hz: float, total_s: float | None = None) -> None:
        self.p, self.rate, self.total_s = params, float(rate_hz), total_s
        self.xi = bearing_positions(params)
        self.t0 = self.t_last = math.nan
        self.rows = self.drops = 0
        self._cols: tuple[str, ...] = ()
        self._i_acc = -1
        self._reset(math.nan)

    def _reset(self, now: float) -> None:
        self._wall0, self._rows0, self._t_at0 = now, self.rows, self.t_last
        self._d = (-math.inf, 0, math.nan)  # (largest |p_i| (m), its bearing (0-based), its lip margin (m))
        self._a_g = 0.0

    def add(self, cols: tuple[str, ...], rows: NDArray[np.float64], now: float) -> None:
        """Twin rows (k, c) with the block's ``cols`` (t, the states of eq 5.2, ..., a_1x, a_1y, ...),
        received at wall time ``now`` (s)."""
        if rows.shape[0] == 0:
            return
        if math.isnan(self._wall0):
            self._wall0 = now
        if cols != self._cols:
            self._cols, self._i_acc = cols, cols.index("a_1x") if "a_1x" in cols else -1
        t = rows[:, 0]
        if math.isnan(self.t0):
            self.t0 = float(t[0])
        elif self.rate > 0:
            gap = round((float(t[0]) - self.t_last) * self.rate) - 1
            self.drops += max(0, gap)
        self.t_last = float(t[-1])
        self.rows += rows.shape[0]
        ns = self.p.n_states
        pvec, qvec, rvec = bearing_kinematics(rows[:, 1:1 + ns], self.xi)
        d = np.sqrt((pvec * pvec).sum(axis=2))  # (k, n) bearing displacements, eq 5.8
        k, i = np.unravel_index(int(np.argmax(d)), d.shape)
        if d[k, i] > self._d[0]:
            lip = LipOffsets.from_vectors(rvec[k:k + 1], qvec[k:k + 1]).offset[0, i]
            self._d = (float(d[k, i]), int(i), self.p.bowl.r_max - float(lip))
        if self._i_acc >= 0:
            a = rows[:, self._i_acc:self._i_acc + 2 * self.p.n_cabinets].reshape(rows.shape[0], -1, 2)
            self._a_g = max(self._a_g, float(np.sqrt((a * a).sum(axis=2)).max()) / self.p.gravity)

    def line(self, now: float, alarms: int) -> str:
        """The status of the rows since the last line ("" before the first row); starts a new interval.

        Example: ``t 12.34 s | d 0.142 m (bearing 3), 9 mm to the lip | a 0.213 g | alarms 2 |
        4096 samples/s | drops 0 | 41 %, ETA 0:07``.
        """
        if self.rows == 0:
            return ""
        wall = now - self._wall0
        n = self.rows - self._rows0
        sps = n / wall if wall > 0 else math.nan
        d, i, margin = self._d
        parts = [f"t {self.t_last:.2f} s"]
        if n:
            lip = f"{abs(margin) * 1e3:.0f} mm {'past' if margin < 0 else 'to'} the lip"
            parts += [f"d {d:.3f} m (bearing {i + 1}), {lip}", f"a {self._a_g:.3f} g"]
        parts += [f"alarms {alarms}", f"{sps:.0f} samples/s" if math.isfinite(sps) else "- samples/s",
                  f"drops {self.drops}"]
        if self.total_s:
            done = min(1.0, (self.t_last - self.t0) / self.total_s)
            speed = (self.t_last - self._t_at0) / wall if wall > 0 and not math.isnan(self._t_at0) else math.nan
            eta = (self.total_s - (self.t_last - self.t0)) / speed if speed > 0 else math.nan
            parts.append(f"{100 * done:.0f} %" + (f", ETA {_clock(eta)}" if math.isfinite(eta) else ""))
        self._reset(now)
        return " | ".join(parts)
