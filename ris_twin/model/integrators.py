"""The integrators, all on the one RHS of ``_kernels``: real-time stepper and reference solver.

* :class:`RealTimeStepper` — fixed-step classical RK4, one step per input sample, resumable block by
  block (the live twin), compiled, deterministic: the same samples give bit-identical states
  whatever the block sizes.
* :func:`simulate_reference` — scipy ``solve_ivp`` DOP853 (rtol 1e-8, atol 1e-10), restarted at
  every input sample where the interpolated input changes slope, so no step crosses a sample.
* :func:`simulate` — either, on a uniform output grid of step ``dt``.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ris_twin.model import _kernels
from ris_twin.model.dynamics import ModelArrays, model_arrays, rhs
from ris_twin.model.errors import ParameterError
from ris_twin.model.excitation import Excitation
from ris_twin.model.params import PlatformParams

__all__ = ["RealTimeStepper", "Trajectory", "simulate", "simulate_reference", "SOLVERS"]

SOLVERS = ("realtime", "reference")
REF_RTOL = 1e-8
REF_ATOL = 1e-10


@dataclass(frozen=True, slots=True)
class Trajectory:
    """A simulated response on a uniform grid.

    Attributes:
        t: (k,) times (s).
        states: (k, ns) states of eq 5.2.
        acc: (k, 3) [u_x'', u_y'', theta''] (m/s^2, rad/s^2).
        ag: (k, 2) table acceleration used at those times (m/s^2).
        solver: ``realtime`` or ``reference``.
        wall_time_s: integration wall time (s).
    """

    t: NDArray[np.float64]
    states: NDArray[np.float64]
    acc: NDArray[np.float64]
    ag: NDArray[np.float64]
    solver: str
    wall_time_s: float


class RealTimeStepper:
    """Fixed-step RK4 that advances one input sample at a time and keeps its state between calls.

    Args:
        params: the platform.
        dt: the sample interval = the step (s).
        y0: initial state (default zeros, eq 5.2 / Ch. 5.2: x(0) = 0).
        ag0: table acceleration at the initial time (m/s^2), default zero.
        t0: initial time (s).
    """

    def __init__(self, params: PlatformParams, dt: float, y0: NDArray[np.float64] | None = None,
                 ag0: tuple[float, float] = (0.0, 0.0), t0: float = 0.0) -> None:
        if not (np.isfinite(dt) and 0.0 < dt <= 0.05):
            raise ParameterError("RealTimeStepper.dt", dt, "must be in (0, 0.05] s")
        self.params = params
        self.dt = float(dt)
        self.arrays: ModelArrays = model_arrays(params)
        self._y0 = np.zeros(params.n_states) if y0 is None else np.array(y0, dtype=np.float64)
        if self._y0.shape != (params.n_states,):
            raise ParameterError("RealTimeStepper.y0", self._y0.shape, f"must have shape ({params.n_states},)")
        self._ag0 = np.array(ag0, dtype=np.float64)
        self._t0 = float(t0)
        self.reset()

    def reset(self) -> None:
        """Back to the initial state."""
        self.y = self._y0.copy()
        self.a0 = self._ag0.copy()
        self.kcur = rhs(self.y, self.a0, self.arrays)
        self.n_steps = 0
        self._t_start = self._t0

    @property
    def t(self) -> float:
        """Time of the current state (s)."""
        return self._t_start + self.n_steps * self.dt

    @property
    def state(self) -> NDArray[np.float64]:
        """A copy of the current state (ns,)."""
        return self.y.copy()

    def snapshot(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], int]:
        """Everything that determines the next steps (state, FSAL derivative, last input, step count)."""
        return self.y.copy(), self.kcur.copy(), self.a0.copy(), self.n_steps

    def restore(self, snap: tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], int]) -> None:
        """Return to a :meth:`snapshot`; stepping on is then bit-identical to stepping from there."""
        y, kcur, a0, n = snap
        self.y, self.kcur, self.a0, self.n_steps = y.copy(), kcur.copy(), a0.copy(), int(n)

    @property
    def derivative(self) -> NDArray[np.float64]:
        """dy/dt at the current state and input (ns,)."""
        return self.kcur.copy()

    def advance(self, ag: NDArray[np.float64], ag_mid: NDArray[np.float64] | None = None
                ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Step through the samples ``ag`` (k, 2) (m/s^2), one step of ``dt`` each.

        Args:
            ag: (k, 2) input at the new samples.
            ag_mid: (k, 2) input at the step midpoints; default the mean of the step's end samples
                (exact when the input is linear between samples, as for the live twin).

        Returns:
            (states, derivs), each (k, ns): the state and its derivative at each new sample.

        Raises:
            ParameterError: ``ag`` is not (k, 2) or holds NaN/inf (nothing is stepped then).
        """
        ag = np.ascontiguousarray(ag, dtype=np.float64)
        if ag.ndim != 2 or ag.shape[1] != 2:
            raise ParameterError("RealTimeStepper.advance(ag)", ag.shape, "must have shape (k, 2)")
        if not np.all(np.isfinite(ag)):
            raise ParameterError("RealTimeStepper.advance(ag)", "NaN/inf", "samples must be finite")
        k = ag.shape[0]
        if ag_mid is None:
            prev = np.vstack([self.a0[None], ag[:-1]]) if k else ag
            ag_mid = 0.5 * (prev + ag)
        ag_mid = np.ascontiguousarray(ag_mid, dtype=np.float64)
        if ag_mid.shape != ag.shape or not np.all(np.isfinite(ag_mid)):
            raise ParameterError("RealTimeStepper.advance(ag_mid)", ag_mid.shape, "must be finite, shaped like ag")
        states = np.empty((k, self.y.shape[0]))
        derivs = np.empty((k, self.y.shape[0]))
        a = self.arrays
        _kernels.rk4_block(self.y, self.kcur, self.a0, ag, ag_mid, self.dt, a.xi, a.mgb, a.cd, a.fr, a.sc, states,
                           derivs)
        self.n_steps += k
        return states, derivs


def _grid(dt: float, duration: float) -> tuple[int, NDArray[np.float64]]:
    if not (np.isfinite(duration) and duration > 0):
        raise ParameterError("duration", duration, "must be a finite time > 0 s")
    if not (np.isfinite(dt) and 0.0 < dt <= 0.05):
        raise ParameterError("dt", dt, "must be in (0, 0.05] s")
    n = int(round(duration / dt))
    return n, dt * np.arange(n + 1)


def _rhs_many(states: NDArray[np.float64], ag: NDArray[np.float64], arrays: ModelArrays) -> NDArray[np.float64]:
    out = np.empty_like(states)
    _kernels.rhs_many(np.ascontiguousarray(states), np.ascontiguousarray(ag), arrays.xi, arrays.mgb, arrays.cd,
                      arrays.fr, arrays.sc, out)
    return out


def internal_step(dt: float, record_dt: float) -> float:
    """The fixed step the stepper takes for output grid ``dt`` and a record sampled at ``record_dt``.

    If the record's samples fall on the output grid (``record_dt`` a whole multiple of ``dt``) the
    step is ``dt`` itself. Otherwise a step straddling a record sample would integrate across the
    kink of the interpolated input (RK4 drops to low order there, 1-2 mm at 50 % of the record):
    the step becomes ``record_dt / ceil(record_dt / dt)`` (<= dt, samples on the step grid) and the
    output grid is interpolated (cubic Hermite, 4th-order like RK4 itself).
    """
    ratio = record_dt / dt
    if abs(ratio - round(ratio)) <= 1e-9 * max(1.0, ratio) and round(ratio) >= 1:
        return dt
    return record_dt / int(np.ceil(ratio - 1e-9))


def _hermite(t_out: NDArray[np.float64], h: float, y: NDArray[np.float64], f: NDArray[np.float64]
             ) -> NDArray[np.float64]:
    """Cubic Hermite interpolation of step-grid states ``y`` (m, ns) with derivatives ``f`` at t_out."""
    k = np.minimum((t_out / h).astype(np.int64), y.shape[0] - 2)
    s = (t_out / h - k)[:, None]
    h00, h10 = (1 + 2 * s) * (1 - s) ** 2, s * (1 - s) ** 2
    h01, h11 = s * s * (3 - 2 * s), s * s * (s - 1)
    return h00 * y[k] + h10 * h * f[k] + h01 * y[k + 1] + h11 * h * f[k + 1]


def simulate_realtime(params: PlatformParams, exc: Excitation, dt: float, duration: float,
                      y0: NDArray[np.float64] | None = None) -> Trajectory:
    """The real-time stepper over the whole record, output on the grid 0, dt, ..., duration."""
    n, t = _grid(dt, duration)
    h = internal_step(dt, exc.dt)
    m = int(np.ceil(t[-1] / h - 1e-9))
    t_steps = h * np.arange(m + 1)
    ag = exc.at(t_steps)
    ag_mid = exc.at(t_steps[:-1] + 0.5 * h)
    start = time.perf_counter()
    stepper = RealTimeStepper(params, h, y0=y0, ag0=(ag[0, 0], ag[0, 1]))
    d0 = stepper.derivative
    states, derivs = stepper.advance(ag[1:], ag_mid)
    states = np.vstack([stepper._y0[None], states])
    derivs = np.vstack([d0[None], derivs])
    if h == dt:
        acc = derivs[: n + 1, 3:6]
        states, ag_out = states[: n + 1], ag[: n + 1]
    else:
        states = _hermite(t, h, states, derivs)
        ag_out = exc.at(t)
        acc = _rhs_many(states, ag_out, stepper.arrays)[:, 3:6]
    wall = time.perf_counter() - start
    return Trajectory(t, states, np.ascontiguousarray(acc), ag_out, "realtime", wall)


def simulate_reference(params: PlatformParams, exc: Excitation, dt: float, duration: float,
                       y0: NDArray[np.float64] | None = None) -> Trajectory:
    """Adaptive DOP853 (rtol 1e-8, atol 1e-10), restarted at every slope change of the input."""
    from scipy.integrate import solve_ivp  # imported here: scipy.integrate costs 0.6 s of start-up

    n, t = _grid(dt, duration)
    arrays = model_arrays(params)
    y = np.zeros(params.n_states) if y0 is None else np.array(y0, dtype=np.float64)
    t_end = t[-1]
    cuts = exc.breakpoints()
    cuts = np.unique(np.concatenate([[0.0], cuts[(cuts > 0.0) & (cuts < t_end)], [t_end]]))
    states = np.empty((n + 1, params.n_states))
    states[0] = y
    start = time.perf_counter()
    out_i = 1
    for ta, tb in zip(cuts[:-1], cuts[1:]):
        a_a, a_b = exc.at(ta), exc.at(tb)
        # inside (ta, tb) the input is exactly linear (no kink): evaluate it in closed form
        slope = (a_b - a_a) / (tb - ta)

        def fun(tt: float, yy: NDArray[np.float64], a_a=a_a, slope=slope, ta=ta) -> NDArray[np.float64]:
            return rhs(yy, a_a + slope * (tt - ta), arrays)

        hi = out_i
        while hi <= n and t[hi] <= tb + 1e-12 * max(1.0, tb):
            hi += 1
        sol = solve_ivp(fun, (ta, tb), y, method="DOP853", rtol=REF_RTOL, atol=REF_ATOL,
                        dense_output=hi > out_i)
        if not sol.success:
            raise RuntimeError(f"reference solver failed on [{ta}, {tb}] s: {sol.message}")
        if hi > out_i:
            states[out_i:hi] = sol.sol(np.minimum(t[out_i:hi], tb)).T
            out_i = hi
        y = sol.y[:, -1]
    wall = time.perf_counter() - start
    ag = exc.at(t)
    acc = _rhs_many(states, ag, arrays)[:, 3:6]
    return Trajectory(t, states, acc, ag, "reference", wall)


def simulate(params: PlatformParams, exc: Excitation, *, solver: str = "realtime", dt: float = 1e-3,
             duration: float | None = None, y0: NDArray[np.float64] | None = None) -> Trajectory:
    """Simulate ``params`` under ``exc`` on the grid 0, dt, ..., duration.

    Args:
        solver: ``realtime`` (fixed-step RK4 of step dt) or ``reference`` (adaptive DOP853).
        duration: default: the record's end plus nothing (use the record length).
    """
    if solver not in SOLVERS:
        raise ParameterError("solver", solver, f"must be one of {SOLVERS}")
    duration = exc.t_end if duration is None else duration
    fn = simulate_realtime if solver == "realtime" else simulate_reference
    return fn(params, exc, dt, duration, y0)
