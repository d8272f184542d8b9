"""The streaming twin engine: input sample blocks in, model state, cabinet accelerations and alarms out.

One RK4 step of ``sample_dt`` per input sample on the model's :class:`RealTimeStepper` (eq 5.2
state, x(0) = 0 at the first sample), so the outputs equal ``model.simulate(..., solver='realtime')``
on the same samples for any block split. ROS-free; the rclpy nodes are thin adapters over it.

The cabinet total accelerations of the block (``a_jx, a_jy``, /ris/twin/cabinet_accel) are eq 5.6
at each cabinet's centroid, as the thesis defines them ("the X_t-Y_t position of the j th
cabinet's centroid"), whatever the alarm's point: the contract's columns mean one thing. The
acceleration alarm evaluates eq 5.6 at ``AlarmConfig.accel_point`` (default the centroid too;
``mass_centre`` = centroid + e, computed beside it for the alarm only).
"""
from __future__ import annotations

import logging
import math
import time
from typing import TYPE_CHECKING

import numpy as np

from ris_twin.model import RealTimeStepper, bearing_positions, cabinet_accelerations, lip_offsets
from ris_twin.sensors import SensorError, average_platform_acceleration, pose_from_string_pots
from ris_twin.twin._ingest import plan
from ris_twin.twin.alarms import (AccelerationAlarm, DisplacementMarginAlarm, HealthMonitor, ImpactAlarm, Issue,
                                  MeasuredImpactAlarm)
from ris_twin.twin.blocks import ALARM_KINDS, ERROR, WARN, OutputBlock, block_columns
from ris_twin.twin.errors import TwinError

if TYPE_CHECKING:
    from collections.abc import Callable

    from numpy.typing import NDArray

    from ris_twin.model import PlatformParams
    from ris_twin.sensors import StringPotLayout
    from ris_twin.twin.alarms import AlarmEvent
    from ris_twin.twin.blocks import InputBlock
    from ris_twin.twin.config import TwinConfig

__all__ = ["TwinEngine"]

_log = logging.getLogger(__name__)
_KIND_ORDER = {k: i for i, k in enumerate(ALARM_KINDS)}


def _axes(deg: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(e_L, e_T) of docs/sensors.md: e_L = (sin phi, cos phi), e_T = R(+90 deg) e_L."""
    phi = math.radians(deg)
    e_l = np.array([math.sin(phi), math.cos(phi)])
    return e_l, np.array([-e_l[1], e_l[0]])


def _warm_kernels(params: PlatformParams, dt: float, layout: StringPotLayout | None) -> None:
    """Run every compiled path of ``process()`` once on two zero samples (stepper, string-pot pose)
    and the NumPy ones after it, so the first real block pays no numba compilation or cache load."""
    ag = np.zeros((2, 2))
    states, derivs = RealTimeStepper(params, dt).advance(ag)
    cabinet_accelerations(params, states, derivs[:, 3:6], ag)
    lip_offsets(states, bearing_positions(params))
    if layout is not None:
        pose_from_string_pots(layout, np.tile(layout.initial_lengths, (2, 1)), ag, (states[:, 0:2], states[:, 2]))


class TwinEngine:
    """The digital twin of one platform, fed block by block.

    Args:
        cfg: the twin configuration.
        clock: wall clock for the overrun check (s), default ``time.perf_counter`` (tests inject one).
    """

    def __init__(self, cfg: TwinConfig, clock: Callable[[], float] = time.perf_counter) -> None:
        self.cfg = cfg
        self._clock = clock
        p = cfg.params
        self._xi = bearing_positions(p)
        self._e_l, self._e_t = cfg.layout.axes if cfg.layout is not None else _axes(cfg.direction_deg)
        self._columns = block_columns(p.n_bearings, p.n_cabinets)
        a = cfg.alarms
        self._impact = ImpactAlarm(p.bowl.r_max, p.n_cabinets, a)
        self._margin = DisplacementMarginAlarm(p.n_cabinets, a)
        self._accel = AccelerationAlarm(p.gravity, a)
        self._measured = MeasuredImpactAlarm(p.gravity, a)
        self._health = HealthMonitor(a)
        _warm_kernels(p, cfg.sample_dt, cfg.layout)  # compile (or load) every kernel before the first block
        self.reset()

    # ------------------------------------------------------------------ public state
    def reset(self) -> None:
        """Forget everything: the next sample initialises the twin again; alarms back to OK."""
        self._stepper: RealTimeStepper | None = None
        self._last_t: float | None = None
        self._last_a: NDArray[np.float64] | None = None
        self._n = 0
        for alarm in (self._impact, self._margin, self._accel, self._measured, self._health):
            alarm.reset()

    @property
    def state(self) -> NDArray[np.float64]:
        """Copy of the current state (ns,) of eq 5.2 (zeros before the first sample)."""
        if self._stepper is None:
            return np.zeros(self.cfg.params.n_states)
        return self._stepper.state

    @property
    def t(self) -> float:
        """Stamp of the last accepted sample (s), NaN before the first."""
        return math.nan if self._last_t is None else self._last_t

    @property
    def n_samples(self) -> int:
        """Output rows produced so far (accepted and bridged samples)."""
        return self._n

    def columns(self) -> list[str]:
        """Column names of ``OutputBlock.block_array()`` (the /ris/twin/block topic)."""
        return list(self._columns)

    def status(self) -> dict[str, AlarmEvent]:
        """The latest event per alarm kind."""
        alarms = (self._impact, self._margin, self._accel, self._measured, self._health)
        return {a.kind: a.status for a in alarms}

    def saved_state(self) -> tuple[float, NDArray[np.float64], NDArray[np.float64]] | None:
        """(t, ag, state) after the last accepted sample (what a checkpoint keeps), None before the first."""
        if self._stepper is None or self._last_t is None or self._last_a is None:
            return None
        return self._last_t, self._last_a.copy(), self._stepper.state

    def resume(self, t: float, ag: NDArray[np.float64], state: NDArray[np.float64], n_samples: int = 0) -> None:
        """Go on from a saved (t, ag, state): the next sample steps on from it exactly as if the twin
        had never stopped (bit for bit, the stepper is restarted there); alarms start from OK.

        Raises:
            TwinError: ``state`` is not the platform's (6 + 2n,) or not finite.
        """
        p = self.cfg.params
        y = np.asarray(state, dtype=np.float64)
        a = np.asarray(ag, dtype=np.float64).reshape(2)
        if y.shape != (p.n_states,) or not (np.isfinite(y).all() and np.isfinite(a).all() and math.isfinite(t)):
            raise TwinError("TwinEngine.resume(state)", y.shape, f"must be {p.n_states} finite values")
        self._stepper = RealTimeStepper(p, self.cfg.sample_dt, y0=y, ag0=(float(a[0]), float(a[1])), t0=float(t))
        self._last_t, self._last_a, self._n = float(t), a.copy(), int(n_samples)

    def midway_balls(self, y: NDArray[np.float64]) -> NDArray[np.float64]:
        """(2n,) ball displacements r_i = p_i / 2 for the platform pose of state ``y`` (each ball midway
        between its bowls), p_i = u + (R(theta) - I) xi_i the bearing displacement."""
        c, s = math.cos(float(y[2])), math.sin(float(y[2]))
        xi = self._xi
        out = np.empty(2 * xi.shape[0])
        out[0::2] = 0.5 * (y[0] + (c - 1.0) * xi[:, 0] - s * xi[:, 1])
        out[1::2] = 0.5 * (y[1] + s * xi[:, 0] + (c - 1.0) * xi[:, 1])
        return out

    def state_from_pose(self, block: InputBlock, ball_offsets: NDArray[np.float64] | None = None
                        ) -> tuple[float, NDArray[np.float64], NDArray[np.float64]] | None:
        """An initial (t, ag, state) at the LAST sample of ``block`` from the measured platform pose.

        The string pots give (u, theta) exactly (the inverse of Ch. 2.3) at every sample; the value
        and rate at the last sample come from a least-squares cubic over the block (give it ~0.1 s:
        with 0.2 mm pot noise the rate is then good to a few mm/s, where 16 samples gave 20-90 mm/s;
        the fit's own error over 0.1 s of a ~2-s response is far below that). Each ball is put midway,
        r_i = p_i / 2 with p_i the bearing displacement (what the thesis' r = u/2 assumes), plus
        ``ball_offsets`` (2n,) if given (the offsets from midway of a checkpoint: they change only as
        the platform rotates, eq 4.2). The balls' positions are the least certain part of such a
        start: on the VERTEQ-II-like record at 60 % they are off by 2-19 mm midway, 2-14 mm with a
        checkpoint's offsets. None without string pots, a layout, or 4 finite samples.
        """
        layout = self.cfg.layout
        if layout is None or block.string_pots is None or block.t.shape[0] == 0:
            return None
        t, dl, d, a = block.t, block.string_pots, block.d, block.a
        ok = np.isfinite(t) & np.isfinite(dl).all(axis=1) & np.isfinite(d).all(axis=1) & np.isfinite(a).all(axis=1)
        if ok.sum() < 4:  # noqa: PLR2004
            return None
        t, dl, d, a = t[ok], dl[ok], d[ok], a[ok]
        try:
            u, th = pose_from_string_pots(layout, dl + layout.initial_lengths, d)
        except SensorError:
            return None
        # The platform's ABSOLUTE pose u + d is smooth (it is isolated); u itself carries the table's
        # broadband motion, which no polynomial follows. So fit u + d and theta with a cubic, and the
        # table's displacement and velocity with the LVDT plus the table accelerometer twice
        # integrated: d(tau) = d0 + v0 tau + S2(tau), S2 = the double integral of a (trapezoids).
        tau = t - t[-1]
        deg = 3 if tau.shape[0] >= 20 else 1  # noqa: PLR2004
        coef = np.polynomial.polynomial.polyfit(tau, np.column_stack([u + d, th]), deg)  # row 0 value, 1 rate
        h = np.diff(tau)[:, None]
        s1 = np.vstack([np.zeros((1, 2)), np.cumsum(0.5 * h * (a[1:] + a[:-1]), axis=0)])
        s2 = np.vstack([np.zeros((1, 2)), np.cumsum(0.5 * h * (s1[1:] + s1[:-1]), axis=0)])
        lin = np.polynomial.polynomial.polyfit(tau - tau[0], d - s2, 1)  # d0, v0 at the window's start
        d_end = lin[0] + lin[1] * (tau[-1] - tau[0]) + s2[-1]
        v_end = lin[1] + s1[-1]
        q0 = np.array([coef[0, 0] - d_end[0], coef[0, 1] - d_end[1], coef[0, 2]])
        dq0 = np.array([coef[1, 0] - v_end[0], coef[1, 1] - v_end[1], coef[1, 2]])
        p = self.cfg.params
        y = np.zeros(p.n_states)
        y[0:3], y[3:6] = q0, dq0
        y[6:] = self.midway_balls(y)
        if ball_offsets is not None:
            y[6:] += np.asarray(ball_offsets, dtype=np.float64).reshape(-1)
        return float(t[-1]), a[-1].copy(), y

    # ------------------------------------------------------------------ processing
    def _integrate(self, segments: list, issues: list[Issue]) -> tuple[list, list, list, list, list]:
        ts, ss, acs, ags, srcs = [], [], [], [], []
        p, dt = self.cfg.params, self.cfg.sample_dt
        for seg in segments:
            if seg.init:
                self._stepper = RealTimeStepper(p, dt, ag0=(float(seg.a[0, 0]), float(seg.a[0, 1])),
                                                t0=float(seg.t[0]))
                s0, d0 = self._stepper.state[None, :], self._stepper.derivative[None, :]
                rest_a = seg.a[1:]
            else:
                s0 = d0 = None
                rest_a = seg.a
            st = self._stepper
            assert st is not None  # noqa: S101  (plan() starts with an init segment)
            saved = st.snapshot()
            states, derivs = st.advance(rest_a)
            if not (np.isfinite(states).all() and np.isfinite(derivs).all()):
                st.restore(saved)
                bad = int(np.argmax(~np.isfinite(states).all(axis=1)))
                stamp = float(seg.t[len(seg.t) - len(rest_a) + bad])
                issues.append(Issue(stamp, ERROR, "diverged",
                                    f"integration diverged at t = {stamp:.6g} s; segment discarded, state kept",
                                    {"t": f"{stamp:.6g}"}))
                _log.error("twin integration diverged at t = %.6g s", stamp)
                if s0 is None:
                    continue
                states, derivs, seg_t, seg_a, seg_src = states[:0], derivs[:0], seg.t[:1], seg.a[:1], seg.src[:1]
            else:
                seg_t, seg_a, seg_src = seg.t, seg.a, seg.src
            if s0 is not None:
                states, derivs = np.vstack([s0, states]), np.vstack([d0, derivs])
            ts.append(seg_t)
            ss.append(states)
            acs.append(derivs[:, 3:6])
            ags.append(seg_a)
            srcs.append(seg_src)
            self._last_t, self._last_a = float(seg_t[-1]), seg_a[-1].copy()
        return ts, ss, acs, ags, srcs

    def _measure(self, block: InputBlock, t: NDArray[np.float64], states: NDArray[np.float64],
                 acc: NDArray[np.float64], ag: NDArray[np.float64], src: NDArray[np.int64], issues: list[Issue]
                 ) -> tuple[NDArray[np.float64] | None, NDArray[np.float64] | None, NDArray[np.float64]]:
        k = t.shape[0]
        layout = self.cfg.layout
        has_pose = layout is not None and block.string_pots is not None
        has_acc = block.platform_accel is not None
        a_meas = np.full((k, 2), np.nan)
        if not (has_pose or has_acc):
            return None, None, a_meas
        e_l, e_t = self._e_l, self._e_t
        residual = np.full((k, 5), np.nan)
        measured = np.full((k, 3), np.nan) if has_pose else None
        real = src >= 0
        if has_pose and measured is not None and layout is not None and block.string_pots is not None:
            dl, d = block.string_pots[src[real]], block.d[src[real]]
            ok = np.isfinite(dl).all(axis=1) & np.isfinite(d).all(axis=1)
            rows = np.flatnonzero(real)[ok]
            if rows.size:
                try:
                    # Newton starts at the predicted pose: two iterations when the twin tracks
                    guess = (states[rows, 0:2], states[rows, 2])
                    u, th = pose_from_string_pots(layout, dl[ok] + layout.initial_lengths, d[ok], guess)
                    measured[rows, 0:2], measured[rows, 2] = u, th
                except SensorError as exc:
                    stamp = float(t[rows[0]])
                    issues.append(Issue(stamp, WARN, "pose", f"measured pose failed: {exc}", {"t": f"{stamp:.6g}"}))
            du = measured[:, 0:2] - states[:, 0:2]
            residual[:, 0], residual[:, 1], residual[:, 2] = du @ e_l, du @ e_t, measured[:, 2] - states[:, 2]
        if has_acc and block.platform_accel is not None:
            ch = block.platform_accel[src[real]]
            ok = np.isfinite(ch).all(axis=1)
            rows = np.flatnonzero(real)[ok]
            if rows.size:
                a_long, a_trans = average_platform_acceleration(ch[ok], self.cfg.polarity)
                a_meas[rows, 0], a_meas[rows, 1] = a_long, a_trans
            th = states[:, 2]
            c, s = np.cos(th), np.sin(th)
            tot = ag + acc[:, 0:2]
            body = np.stack([c * tot[:, 0] + s * tot[:, 1], -s * tot[:, 0] + c * tot[:, 1]], axis=1)  # R^T a_O
            residual[:, 3] = a_meas[:, 0] - body @ e_l
            residual[:, 4] = a_meas[:, 1] - body @ e_t
        return measured, residual, a_meas

    def process(self, block: InputBlock) -> OutputBlock:
        """Integrate one block of samples and evaluate the alarms on every resulting row.

        Never raises on bad samples: they are dropped or bridged and reported as ``health`` events.

        Returns:
            The rows of this block (plus bridged samples of gaps), the events raised or cleared by
            them, and the latest status of every alarm kind.
        """
        start = self._clock()
        segments, issues = plan(block, self._last_t, self._last_a, self.cfg.sample_dt, self.cfg.alarms)
        ts, ss, acs, ags, srcs = self._integrate(segments, issues)
        p = self.cfg.params
        ns, nc = p.n_states, p.n_cabinets
        if ts:
            t, states, acc, ag, src = (np.concatenate(ts), np.vstack(ss), np.vstack(acs), np.vstack(ags),
                                       np.concatenate(srcs))
        else:
            t, states, acc, ag = np.empty(0), np.empty((0, ns)), np.empty((0, 3)), np.empty((0, 2))
            src = np.empty(0, dtype=np.int64)
        k = t.shape[0]
        self._n += k
        # eq 5.6 at the cabinet centroids (the block's a_jx, a_jy); the alarm at cfg.alarms.accel_point
        cab = cabinet_accelerations(p, states, acc, ag) if k else np.empty((0, nc, 2))
        cab_alarm = cab if self.cfg.alarms.accel_point == "centroid" or not k else \
            cabinet_accelerations(p, states, acc, ag, point=self.cfg.alarms.accel_point)
        measured, residual, a_meas = self._measure(block, t, states, acc, ag, src, issues)
        events: list[AlarmEvent] = []
        if k:
            lip = lip_offsets(states, self._xi)  # |r_i|, |q_i|: the impact rule of the model
            th = states[:, 2]
            c, s = np.cos(th)[:, None], np.sin(th)[:, None]
            xi = self._xi
            px = states[:, 0:1] + (c - 1.0) * xi[None, :, 0] - s * xi[None, :, 1]
            py = states[:, 1:2] + s * xi[None, :, 0] + (c - 1.0) * xi[None, :, 1]
            events += self._impact.update(t, lip.r, lip.q)
            events += self._margin.update(t, np.sqrt(px * px + py * py))
            events += self._accel.update(t, np.sqrt(cab_alarm[..., 0] ** 2 + cab_alarm[..., 1] ** 2))
            if block.platform_accel is not None:
                events += self._measured.update(t, a_meas)
        elapsed = self._clock() - start
        span = k * self.cfg.sample_dt
        if k and elapsed > max(span, self.cfg.alarms.overrun_min_s):
            stamp = float(t[-1])
            issues.append(Issue(stamp, WARN, "overrun",
                                f"integrator overrun: the block of {k} samples ({span:.4g} s) took {elapsed:.4g} s",
                                {"elapsed_s": f"{elapsed:.4g}", "span_s": f"{span:.4g}", "samples": str(k)}))
        events += self._health.update(t, issues)
        for issue in issues:
            _log.debug("twin health: %s", issue.message)
        events.sort(key=lambda e: (e.stamp if math.isfinite(e.stamp) else math.inf, _KIND_ORDER[e.kind]))
        return OutputBlock(t, states, acc, cab, measured, residual, tuple(events), self.status())
