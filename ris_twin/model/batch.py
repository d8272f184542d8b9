"""Batch runner: many configurations and scalings at once (the studies' engine).

Each case runs the real-time stepper's compiled kernel (``nogil``), so a thread pool runs cases on
all cores without pickling; the peak responses come from the same :func:`response.response` as a
single run. Results are independent of the number of workers and of the case order.
"""
from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

from ris_twin.model.excitation import Excitation
from ris_twin.model.integrators import simulate
from ris_twin.model.params import PlatformParams
from ris_twin.model.response import Response, response

__all__ = ["BatchCase", "run_batch"]


@dataclass(frozen=True, slots=True)
class BatchCase:
    """One trial: a platform, its excitation (already scaled and directed) and the duration (s)."""

    params: PlatformParams
    excitation: Excitation
    duration: float | None = None


def _run_one(case: BatchCase, dt: float) -> Response:
    traj = simulate(case.params, case.excitation, solver="realtime", dt=dt, duration=case.duration)
    return response(case.params, traj.t, traj.states, traj.acc, traj.ag)


def run_batch(cases: Sequence[BatchCase], *, dt: float = 1e-3, workers: int | None = None,
              progress: Callable[[int, int], None] | None = None) -> list[Response]:
    """Run every case with the real-time stepper of step ``dt``; results in the order of ``cases``.

    Args:
        workers: threads (default: all cores).
        progress: called as ``progress(done, total)`` after each case.
    """
    workers = workers or os.cpu_count() or 1
    out: list[Response | None] = [None] * len(cases)
    if workers == 1:
        for i, c in enumerate(cases):
            out[i] = _run_one(c, dt)
            if progress:
                progress(i + 1, len(cases))
        return out  # type: ignore[return-value]
    with ThreadPoolExecutor(max_workers=workers) as pool:
        futures = {pool.submit(_run_one, c, dt): i for i, c in enumerate(cases)}
        done = 0
        for fut in list(futures):
            out[futures[fut]] = fut.result()
            done += 1
            if progress:
                progress(done, len(cases))
    return out  # type: ignore[return-value]
