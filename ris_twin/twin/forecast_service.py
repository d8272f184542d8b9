"""The impact forecast of a live twin: the run's monitor and the thread that runs its forecasts (ROS-free).

The twin node owns one :class:`ForecastService`. The session hands it every output block with its
input (:meth:`ForecastService.feed`, on the twin's thread: cheap, the observer's step and a job in a
one-slot mailbox); the service's own thread takes the newest job, runs the forecasts
(:meth:`ris_twin.twin.lookahead.ForecastMonitor.run`, numba ``nogil`` kernels, so the twin's thread
keeps running) and calls ``on_result`` with the result, its alarm transitions and the trajectory
rows. A job replaced before the thread took it is a late forecast: dropped and counted
(``ForecastMonitor.stats.dropped``, in the alarm's ``dropped`` value). A forecast that raises is
logged once per reason and the service goes on (the twin never stops for its forecast).
"""
from __future__ import annotations

import logging
import math
import threading
from typing import TYPE_CHECKING, Any

import numpy as np

from ris_twin.errors import RisTwinError, one_line
from ris_twin.twin.lookahead import DriveSpec, ForecastConfig, ForecastMonitor, drive_for_run

if TYPE_CHECKING:
    from collections.abc import Callable

    from numpy.typing import NDArray

    from ris_twin.model import PlatformParams
    from ris_twin.twin.blocks import AlarmEvent, InputBlock, OutputBlock
    from ris_twin.twin.lookahead import ForecastResult

__all__ = ["ForecastService"]

_log = logging.getLogger(__name__)


def _observer(params: PlatformParams, dt: float) -> Any:
    try:
        from ris_twin.twin.observer import StateObserver
    except ImportError:  # pragma: no cover - the observer ships with the package
        return None
    return StateObserver(params, dt)


class ForecastService:
    """The forecast of the twin's current run.

    Args:
        cfg: the forecast settings. drive: where the drive comes from.
        on_result: called on the forecast thread with (result, alarm transitions, trajectory rows).
        log: one-line messages for the node's log (called from either thread).
        threaded: False runs each forecast inside :meth:`feed` (tests, offline replays).
    """

    def __init__(self, cfg: ForecastConfig, drive: DriveSpec,
                 on_result: Callable[[ForecastResult, list[AlarmEvent], NDArray[np.float64]], None],
                 log: Callable[[str], None] | None = None, *, threaded: bool = True) -> None:
        self.cfg, self.drive_spec, self.on_result = cfg, drive, on_result
        self._say = log or _log.info
        self.monitor: ForecastMonitor | None = None
        self.problem = ""  # why there is no forecast ('' when there is one)
        self._lock = threading.Condition()
        self._stop = False
        self._said: set[str] = set()
        self.threaded = threaded
        self._thread: threading.Thread | None = None
        if threaded:
            self._thread = threading.Thread(target=self._loop, name="ris_twin-forecast", daemon=True)
            self._thread.start()

    def bind(self, params: PlatformParams, rate_hz: float, direction_deg: float, run_doc: dict | None) -> bool:
        """A run's platform, rate, direction and test_info: a new monitor (True), or why not in
        :attr:`problem` (False; said once)."""
        with self._lock:
            self.monitor = None
            try:
                drive = drive_for_run(self.drive_spec, run_doc, rate_hz, direction_deg)
                self.monitor = ForecastMonitor(params, 1.0 / rate_hz, drive, self.cfg,
                                               observer=_observer(params, 1.0 / rate_hz)
                                               if self.cfg.source == "estimated" else None)
            except RisTwinError as exc:
                self.problem = f"impact forecast off: {exc}"
                self._once(self.problem)
                return False
            self.problem = ""
            self._say(f"impact forecast on: drive {drive.name} ({drive.a.shape[0] * drive.dt:.1f} s from t = "
                      f"{drive.t0:g} s), {self.cfg.horizon_s:g}-s horizon at {self.cfg.rate_hz:g} Hz, warning "
                      f"{self.cfg.margin_m * 1e3:g} mm before the lip, from the {self.cfg.source.replace('_', '-')} state")
            return True

    def reset(self) -> None:
        """A new run segment (a restart, a source that restarted): forget the state and the latch."""
        with self._lock:
            if self.monitor is not None:
                self.monitor.reset()

    def feed(self, out: OutputBlock, block: InputBlock) -> None:
        """The twin's output block and the input block it integrated (on the twin's thread)."""
        mon = self.monitor
        if mon is None or len(out) == 0:
            return
        ag = block.a
        if block.t.shape[0] != len(out) or not np.array_equal(block.t, out.t):  # bridged rows: interpolate
            ag = np.column_stack([np.interp(out.t, block.t, block.a[:, i]) for i in range(2)])
        with self._lock:
            try:
                job = mon.push(out, out.t, ag)
            except RisTwinError as exc:
                self._once(f"impact forecast: observer step refused: {exc}")
                mon.reset()
                return
            if job is not None:
                self._lock.notify()
        if job is not None and not self.threaded:
            self._run_one()

    def _loop(self) -> None:
        while True:
            with self._lock:
                while not self._stop and (self.monitor is None or self.monitor.pending is None):
                    self._lock.wait(0.5)
                if self._stop:
                    return
            self._run_one()

    def _run_one(self) -> None:
        with self._lock:
            mon = self.monitor
            job = mon.take_job() if mon is not None else None
        if mon is None or job is None:
            return
        try:
            res = mon.run(job)
            with self._lock:
                if mon is not self.monitor:  # rebound meanwhile: a result of the old run
                    return
                events = mon.take(res)
            self.on_result(res, events, mon.trajectory(res))
        except Exception as exc:  # noqa: BLE001 - the forecast must never stop the twin; said once per reason
            self._once(f"impact forecast failed at t = {job.t0:.3f} s: {one_line(exc)}")

    def _once(self, text: str) -> None:
        key = text.split(" at t = ")[0]
        if key not in self._said:
            self._said.add(key)
            self._say(text)

    def summary(self) -> dict[str, Any]:
        """Figures of the run's forecasts: jobs, done, dropped, warnings, first warning (stamp, lead),
        compute time p50/p99 (s)."""
        mon = self.monitor
        if mon is None:
            return {"problem": self.problem}
        st = mon.stats
        c = np.array(st.compute_s) if st.compute_s else np.array([math.nan])
        return {"jobs": st.jobs, "done": st.done, "dropped": st.dropped, "warnings": st.warnings,
                "first_warning": st.first_warning, "compute_p50_s": float(np.nanpercentile(c, 50)),
                "compute_p99_s": float(np.nanpercentile(c, 99))}

    def close(self) -> None:
        """Stop the thread (a forecast in progress finishes first)."""
        with self._lock:
            self._stop = True
            self._lock.notify_all()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
