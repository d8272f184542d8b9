"""The 640-trial study on SIMD lanes (ris_twin.model.run_lanes) against today's sweep, in one process.

1. Today's path: ``study.runner.run_trials(..., scheduler="local", engine="batch")`` (threads over run_batch,
   one trial per task: the sweep before issue 13; ``engine="lanes"``, now the sweep's default, is run_lanes).
2. ``run_lanes`` on the same trials (cases built as ``runner.run_chunk`` builds them), full runs.
3. ``run_lanes(..., stop_after_impact_s=1.0)``: a trial stops 1 s after its first impact.
Wall times (best of N), CPU seconds, ratios, trials/s and the number of statuses that differ (must be 0);
then the lane kernel itself at 1 lane against L lanes (one thread: SIMD's share, measured), and what
numba's ``inspect_asm()`` shows of the per-lane loops (packed ``vmulpd %ymm`` etc. or scalar ``vmulsd``).
Run: .venv/bin/python bench/bench_lanes.py [--repeat 2]
"""
from __future__ import annotations

import argparse
import os
import re
import time
from collections.abc import Callable
from typing import Any

import numba
import numpy as np

from ris_twin.model import BatchCase, Excitation, PlatformParams, _lanes, run_lanes
from ris_twin.model.lanes import DEFAULT_LANES
from ris_twin.motion import verteq2
from ris_twin.study.grid import build_trials
from ris_twin.study.inputs import table_components
from ris_twin.study.runner import classify, run_trials, trial_params

SCALES = [float(s) for s in range(5, 101, 5)]
DT = 2e-3


def best_of(fn: Callable[[], Any], n: int) -> tuple[float, float, Any]:
    """(best wall s, CPU s of that run, its result)."""
    best = (np.inf, 0.0, None)
    for _ in range(n):
        t, c = time.perf_counter(), time.process_time()
        out = fn()
        wall, cpu = time.perf_counter() - t, time.process_time() - c
        if wall < best[0]:
            best = (wall, cpu, out)
    return best


def _asm_report() -> None:
    """Compile uncached copies of the per-lane kernels (cached code cannot be inspected) and count instructions."""
    L, n = 16, 4
    ns = 6 + 2 * n
    z = np.zeros
    rng = np.random.default_rng(0)
    y = rng.normal(0, 0.01, (ns, L))
    opts = {"cache": False, "nogil": True, "fastmath": False, "error_model": "numpy"}
    rhs = numba.njit(**opts)(_lanes._rhs_lanes.py_func)
    rhs(y, z(L), z(L), z((n, L)), z((n, L)), z((n, L)), z((n, L)), z((n, L)), np.ones((12, L)), z((ns, L)), z(L),
        z(L), z((8, L)), False, L)
    obs = numba.njit(**opts)(_lanes._observe.py_func)
    obs(y, y, z(L), z(L), z(L), z(L), z((n, L)), z((n, L)), *(z((1, L)) for _ in range(6)), z((n, L)), z((n, L)),
        z((n, L)), z(L), z((n, L)), z((n, L)), z(L), L)
    pats = {"packed ymm (v{mul,add,sub,div}pd %ymm)": r"\bv(?:mul|add|sub|div)pd\s[^\n]*%ymm",
            "packed zmm": r"\bv(?:mul|add|sub|div)pd\s[^\n]*%zmm",
            "packed sqrt ymm (vsqrtpd)": r"\bvsqrtpd\s[^\n]*%ymm",
            "scalar (v{mul,add,sub,div}sd)": r"\bv(?:mul|add|sub|div)sd\b",
            "fused multiply-add (vfmadd*)": r"\bvfn?m(?:add|sub)"}
    for name, k in (("_rhs_lanes", rhs), ("_observe", obs)):
        asm = "\n".join(k.inspect_asm().values())
        counts = ", ".join(f"{label}: {len(re.findall(p, asm))}" for label, p in pats.items())
        print(f"  {name}: {counts}")
    print("  (scalar instructions remain in the remainder loops and the loop set-up; no FMA: no contraction, the "
          "rounding is the scalar kernel's)")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=2, help="best of N for each timed run (default 2)")
    args = ap.parse_args()
    m = verteq2()
    trials = build_trials(["verteq2"], SCALES, [1, 2, 4, 8], [0.0, 0.12, 0.24, 0.36], [0.0, 90.0], DT)
    base = PlatformParams()
    motions = {"verteq2": (m.ag, m.dt)}
    n = len(trials)

    def cases() -> list[BatchCase]:
        return [BatchCase(trial_params(base, t), Excitation(m.dt, table_components(m.ag, t.scale, t.direction_deg)))
                for t in trials]

    # warm-up: kernels loaded from the cache, pools started
    run_trials(base, trials[:2], motions, lambda _row: None, scheduler="local", engine="batch")
    run_lanes(cases()[:2], dt=DT)
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}; {n} trials, dt = {DT * 1e3:g} ms, "
          f"record {m.duration:.0f} s at {m.dt * 1e3:.3f} ms (step {m.dt / 2 * 1e3:.4f} ms); best of {args.repeat}")

    def today() -> dict[str, dict[str, Any]]:
        rows: dict[str, dict[str, Any]] = {}
        run_trials(base, trials, motions, lambda row: rows.__setitem__(row["trial_id"], row), scheduler="local",
                   engine="batch")
        return rows

    def lanes(stop: float | None) -> Callable[[], list[Any]]:
        return lambda: run_lanes(cases(), dt=DT, stop_after_impact_s=stop)

    w0, c0, rows = best_of(today, args.repeat)
    w1, c1, full = best_of(lanes(None), args.repeat)
    w2, c2, early = best_of(lanes(1.0), args.repeat)
    status0 = [rows[t.trial_id]["status"] for t in trials]
    for label, w, c, res in (("today's sweep (run_trials, batch)", w0, c0, None),
                             ("run_lanes, full runs", w1, c1, full),
                             ("run_lanes, stop 1 s after impact", w2, c2, early)):
        line = f"{label:34s}: {w:6.2f} s wall, {c:6.2f} CPU s, {n / w:6.1f} trials/s, {w0 / w:5.2f} x today"
        if res is not None:
            st = [classify(r.d_max_m, r.a_max_g, r.impact) for r in res]
            line += f"; statuses differing: {sum(a != b for a, b in zip(status0, st))}"
        print(line)
    pre = [i for i, s in enumerate(status0) if s != "impact"]
    for col in ("a_max_g", "d_max_m", "theta_max_rad"):
        a = np.array([rows[trials[i].trial_id][col] for i in pre])
        b = np.array([getattr(full[i], col) for i in pre])
        big = np.abs(a) > 1e-6
        print(f"  lanes (step grid) vs today (2-ms grid), {len(pre)} pre-impact trials, {col:13s}: max rel diff "
              f"{np.max(np.abs(b - a)[big] / np.abs(a)[big]):.2e}")
    imp = [i for i, s in enumerate(status0) if rows[trials[i].trial_id]["impact"]]
    dt_imp = max(abs(rows[trials[i].trial_id]["impact_time_s"] - full[i].impact_time_s) for i in imp)
    same_b = sum(rows[trials[i].trial_id]["impact_bearing"] == full[i].impact_bearing for i in imp)
    print(f"  {len(imp)} impacts: time within {dt_imp * 1e3:.2f} ms of today's, same bearing in {same_b}")

    print("\nthe lane kernel itself, one thread, 32 trials of N = 4, e 0.24 m (25 % .. 100 %), full runs:")
    sub = [c for c, t in zip(cases(), trials) if t.n_cabinets == 4 and t.ecc_m == 0.24 and t.scale >= 25.0]
    times = {}
    for L in (1, 4, 8, 16, 32):
        times[L] = best_of(lambda L=L: run_lanes(sub, dt=DT, workers=1, lanes=L), max(2, args.repeat))[0]
    for L, w in times.items():
        print(f"  {L:2d} lanes: {w:6.3f} s ({w / len(sub) * 1e3:5.1f} ms/trial), {times[1] / w:4.2f} x 1 lane"
              f"{'  <- default' if L == DEFAULT_LANES else ''}")
    print("\ninspect_asm() of the per-lane kernels (uncached copies, same options):")
    _asm_report()


if __name__ == "__main__":
    main()
