"""The sweep (incremental dynamic analysis of thesis Ch. 5.5.3): grid -> trials -> tables -> figures."""
from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ris_twin.model import PlatformParams
from ris_twin.motion import GroundMotion
from ris_twin.study.curves import performance_curves
from ris_twin.study.errors import StudyError
from ris_twin.study.grid import SWEEP_DT, build_trials
from ris_twin.study.runner import run_trials
from ris_twin.study.store import PARTIAL_NAME, PartialLog, check_platform, read_partial, write_results

__all__ = ["SweepResult", "run_sweep"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SweepResult:
    """What a sweep produced.

    Attributes:
        results: one row per trial (the contents of results.csv), in grid order.
        curves: :func:`performance_curves` of ``results``.
        n_run: trials simulated by this call.
        n_skipped: trials found finished in ``partial.csv``.
        wall_time_s: wall time of the simulations (s).
        figures: PNG files written.
    """

    results: pd.DataFrame
    curves: pd.DataFrame
    n_run: int
    n_skipped: int
    wall_time_s: float
    figures: list[Path] = field(default_factory=list)


def run_sweep(motions: Sequence[GroundMotion], scales: Sequence[float], cabinets: Sequence[int],
              eccs: Sequence[float], directions: Sequence[float], out_dir: str | Path, *,
              base: PlatformParams | None = None, dt: float = SWEEP_DT, scheduler: str = "local",
              workers: int | None = None, progress: Callable[[int, int], None] | None = None,
              figures: bool = True, dask_processes: bool = True, after_impact_s: float | None = None,
              engine: str = "lanes") -> SweepResult:
    """Run the full factorial sweep into ``out_dir``, resuming from ``out_dir/partial.csv``.

    Args:
        motions: the records (names unique); each trial scales one of them.
        scales: scale factors (%); cabinets: N values; eccs: e_y (m); directions: degrees.
        out_dir: results folder (created).
        base: platform defaults (bowl, damping, mass), default the thesis' calibrated platform.
        dt: integration step (s), default ``SWEEP_DT`` = 2 ms (verified against 1 ms, docs/study.md).
        scheduler: ``local``, ``dask-local:N`` or ``tcp://HOST:PORT``.
        progress: ``progress(done, total)`` after each finished trial (counting skipped ones).
        after_impact_s: each trial stops this long after its first impact (None: the whole record;
            statuses and break points do not depend on it, post-impact peaks do: Ch. 5.5.1).
        engine: ``lanes`` (default) or ``batch`` (the per-trial engine, ``runner.run_trials``).

    Raises:
        StudyError: empty grid, bad dt, or duplicate motion names.
    """
    if not (np.isfinite(dt) and 0 < dt <= 0.01):
        raise StudyError("--dt", dt, "must be in (0, 0.01] s")
    names = [m.name for m in motions]
    if len(set(names)) != len(names):
        raise StudyError("--motion", names, "record names must be unique")
    base = base or PlatformParams()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    trials = build_trials(names, scales, cabinets, eccs, directions, dt, after_impact_s)
    if not trials:
        raise StudyError("grid", 0, "the sweep has no trials")
    check_platform(out, base)
    done = read_partial(out / PARTIAL_NAME)
    todo = [t for t in trials if t.trial_id not in done]
    n_skip = len(trials) - len(todo)
    log.info("sweep: %d trials, %d already done, %d to run", len(trials), n_skip, len(todo))
    count = [n_skip]
    if progress:
        progress(n_skip, len(trials))
    data = {m.name: (np.asarray(m.ag, dtype=np.float64), m.dt) for m in motions}
    start = time.perf_counter()
    with PartialLog(out / PARTIAL_NAME) as plog:
        def on_row(row: dict[str, Any]) -> None:
            plog.append(row)
            done[row["trial_id"]] = row
            count[0] += 1
            if progress:
                progress(count[0], len(trials))

        n_run = run_trials(base, todo, data, on_row, scheduler=scheduler, workers=workers,
                           dask_processes=dask_processes, engine=engine)
    wall = time.perf_counter() - start
    table = write_results([done[t.trial_id] for t in trials], out)
    curves = performance_curves(table)
    curves.to_csv(out / "performance_curves.csv", index=False)
    pngs: list[Path] = []
    if figures:
        from ris_twin.study.figures import write_figures

        pngs = write_figures(table, curves, out)
    return SweepResult(table, curves, n_run, n_skip, wall, pngs)
