"""The pulse (abrupt table displacement) test of thesis Ch. 2.2.4.

The table moves by ``disp`` at the constant velocity ``vel`` and then stays put, so the isolated
platform is released into free response (10, 15, 20 cm at 75 cm/s in the tests of Ch. 2.2.4; the
model calibration of Ch. 6 uses 15 cm at 75 cm/s).

Shape: each velocity change is a haversine (raised-cosine) acceleration pulse of length
``ramp_time``, ``a(tau) = A (1 - cos(2 pi tau / T_r)) / 2`` with ``A = 2 vel / T_r``. Acceleration
and jerk are continuous (a hydraulic table cannot step its acceleration), each ramp moves the table
``vel T_r / 2``, so the constant-velocity phase lasts ``disp / vel - T_r``. By default ``T_r`` is
chosen so that the peak acceleration ``2 vel / T_r`` equals the table's rated 1.2 g (Ch. 2.2.4:
"capable of reproducing ground motions with peak acceleration of 1.2g under the maximum payload"):
``T_r = 2 vel / (1.2 g)`` = 0.127 s at 0.75 m/s.

The sampled pulse is corrected (amplitude of the first ramp; amplitude and an odd sine term of the
second) so that the trapezoidal integrals used by ``GroundMotion.velocity()``/``displacement()``
reach exactly ``vel`` and end exactly at velocity 0 and displacement ``disp``.
"""
from __future__ import annotations

import math

import numpy as np

from ris_twin.motion._ends import fix_ends
from ris_twin.motion.errors import MotionError
from ris_twin.motion.ground_motion import G, GroundMotion

__all__ = ["TABLE_PEAK_ACCEL_G", "pulse"]

TABLE_PEAK_ACCEL_G = 1.2
"""Rated peak acceleration of the Alabama shake table at full payload [g] (thesis Ch. 2.2.4)."""

_DT_PULSE = 1.0 / 1024.0


def _check(name: str, value: float, lo: float, hi: float, lo_open: bool = True) -> None:
    ok = math.isfinite(value) and (value > lo if lo_open else value >= lo) and value <= hi
    if not ok:
        bracket = "(" if lo_open else "["
        raise MotionError(f"pulse.{name}", value, f"must be in {bracket}{lo:g}, {hi:g}]")


def pulse(disp: float = 0.15, vel: float = 0.75, ramp_time: float | None = None,
          dt: float = _DT_PULSE, duration: float = 30.0, start: float = 0.5) -> GroundMotion:
    """The pulse-test table acceleration: move ``disp`` at ``vel``, then hold (free response).

    Args:
        disp: table displacement [m], in (0, 0.5].
        vel: constant table velocity [m/s], in (0, 2].
        ramp_time: length of each haversine acceleration ramp [s]; ``None`` gives
            ``2 vel / (1.2 g)`` (peak acceleration at the table's rating). Must satisfy
            ``vel * ramp_time <= disp``.
        dt: sample interval [s], in (0, ramp_time / 16].
        duration: record duration [s] (samples 0..duration), at least the pulse end.
        start: time the table starts moving [s], >= 0.

    Returns:
        The acceleration record; ``displacement()`` is the table (LVDT) displacement history.

    Raises:
        MotionError: a parameter out of range (names ``pulse.<field>`` and the range).
    """
    _check("disp", disp, 0.0, 0.5)
    _check("vel", vel, 0.0, 2.0)
    derived = ramp_time is None
    t_r = 2.0 * vel / (TABLE_PEAK_ACCEL_G * G) if ramp_time is None else float(ramp_time)
    how = f" (derived from the {TABLE_PEAK_ACCEL_G:g} g table rating)" if derived else ""
    if not (math.isfinite(t_r) and t_r > 0):
        raise MotionError("pulse.ramp_time", t_r, "must be finite and > 0")
    if vel * t_r > disp * (1 + 1e-12):
        raise MotionError("pulse.ramp_time", t_r, f"must be in (0, disp/vel = {disp / vel:g}] s "
                          f"so that the two ramps fit in disp{how}")
    _check("dt", dt, 0.0, t_r / 16)
    _check("start", start, 0.0, 1e4, lo_open=False)
    t_c = disp / vel - t_r
    t_end = start + 2 * t_r + t_c
    _check("duration", duration, t_end, 1e5, lo_open=False)

    n = int(math.floor(duration / dt + 1e-9)) + 1
    t = np.arange(n) * dt

    def ramp(t_begin: float) -> tuple[np.ndarray, np.ndarray]:
        tau = t - t_begin
        inside = (tau > 0) & (tau < t_r)
        phase = 2 * math.pi * np.where(inside, tau, 0.0) / t_r
        hav = np.where(inside, 0.5 * (1 - np.cos(phase)), 0.0)
        odd = np.where(inside, np.sin(phase), 0.0)
        return hav, odd

    up, _ = ramp(start)
    down, odd = ramp(start + t_r + t_c)
    if not (np.any(up > 0) and np.any(down > 0)):
        raise MotionError("pulse.dt", dt, f"must resolve the {t_r:g} s ramps")
    a_up = up * (vel / (dt * float(np.sum(up))))  # trapezoid velocity after the ramp = vel
    a = fix_ends(a_up - down * (2 * vel / t_r), dt, down, odd, v_end=0.0, d_end=disp)
    src = (f"ris_twin.motion.pulse(disp={disp:g}, vel={vel:g}, ramp_time={t_r:g}, dt={dt:g}, "
           f"duration={duration:g}, start={start:g})")
    return GroundMotion(a, dt, f"pulse {disp * 100:g} cm @ {vel * 100:g} cm/s", src)
