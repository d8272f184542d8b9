"""The thesis' 640-trial study (Ch. 5.5.3): wall time, 2 ms vs 1 ms agreement, speed-up over the reference.

1. The default sweep (VERTEQ-II-like, 5..100 % x N 1,2,4,8 x e 0..36 cm x 2 directions) at dt = 1 ms
   with ``--scheduler local`` (threads over the nogil kernel, all cores), and again at dt = 2 ms.
2. Peak responses at 2 ms against 1 ms on the pre-impact trials (status not ``impact`` at 1 ms).
3. Three of the same trials with ``simulate(..., solver='reference')`` (adaptive DOP853) vs the
   real-time stepper at 1 ms: integration wall time ratio.
Optionally also ``dask-local:N`` (argument ``--dask N``).
Run: .venv/bin/python bench/bench_study.py [--dask 2] [--skip-2ms]
"""
from __future__ import annotations

import argparse
import os
import tempfile
import time

import numpy as np
import pandas as pd

from ris_twin.model import Excitation, PlatformParams, simulate
from ris_twin.study import (build_trials, load_motions, parse_cabinets, parse_directions, parse_ecc, parse_scales,
                            run_sweep)
from ris_twin.study.grid import DEFAULT_CABINETS, DEFAULT_DIRECTIONS, DEFAULT_ECC, DEFAULT_SCALES
from ris_twin.study.inputs import table_components
from ris_twin.study.runner import trial_params

GRID = (parse_scales(DEFAULT_SCALES), parse_cabinets(DEFAULT_CABINETS), parse_ecc(DEFAULT_ECC),
        parse_directions(DEFAULT_DIRECTIONS))
SAMPLE = [(50.0, 1, 0.12, 90.0), (50.0, 4, 0.24, 90.0), (50.0, 8, 0.36, 0.0)]


def _sweep(motions, dt: float, scheduler: str = "local") -> tuple[pd.DataFrame, float]:  # type: ignore[no-untyped-def]
    """Run the grid; prints the CPU seconds this process used (load-independent cost)."""
    with tempfile.TemporaryDirectory() as out:
        t, c = time.perf_counter(), time.process_time()
        res = run_sweep(motions, *GRID, out, dt=dt, scheduler=scheduler, figures=False)
        wall, cpu = time.perf_counter() - t, time.process_time() - c
        print(f"  [{scheduler}, dt = {dt * 1e3:g} ms: {cpu:.1f} CPU s in this process, "
              f"{cpu / wall:.2f} cores busy on average, load average now {os.getloadavg()[0]:.2f}]")
        return res.results, wall


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--dask", type=int, default=0, help="also run with dask-local:N")
    ap.add_argument("--skip-2ms", action="store_true")
    args = ap.parse_args()
    motions = load_motions("verteq2")
    m = motions[0]
    n = len(build_trials([m.name], *GRID, 1e-3))
    # warm-up: numba loads its on-disk cache, pools start
    with tempfile.TemporaryDirectory() as out:
        run_sweep(motions, [50.0], [1, 8], [0.12], [90.0], out, figures=False)
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}")
    r1, w1 = _sweep(motions, 1e-3)
    print(f"{n} trials, dt = 1 ms, local:   {w1:6.1f} s  ({w1 / n * 1e3:.0f} ms/trial)")
    if args.dask:
        rd, wd = _sweep(motions, 1e-3, f"dask-local:{args.dask}")
        same = np.array_equal(rd[["a_max_g", "d_max_m", "theta_max_rad"]].to_numpy(),
                              r1[["a_max_g", "d_max_m", "theta_max_rad"]].to_numpy())
        print(f"{n} trials, dt = 1 ms, dask-local:{args.dask}: {wd:6.1f} s  (bit-identical to local: {same})")
    if not args.skip_2ms:
        r2, w2 = _sweep(motions, 2e-3)
        print(f"{n} trials, dt = 2 ms, local:   {w2:6.1f} s  ({w2 / n * 1e3:.0f} ms/trial)")
        pre = (r1["status"] != "impact").to_numpy()
        for col in ("d_max_m", "a_max_g", "theta_max_rad"):
            a, b = r1[col].to_numpy()[pre], r2[col].to_numpy()[pre]
            big = np.abs(a) > (1e-4 if col == "theta_max_rad" else 1e-3)
            rel = np.abs(b - a)[big] / np.abs(a)[big]
            print(f"  2 ms vs 1 ms, {pre.sum()} pre-impact trials, {col:14s}: max rel diff {rel.max():.2e}, "
                  f"median {np.median(rel):.2e}")
        same_status = (r1["status"] == r2["status"]).mean()
        print(f"  status (impact/accel/ok) identical on {same_status * 100:.1f} % of all trials")
    print("speed-up of the real-time stepper (1 ms) over the reference solver, same trials:")
    base = PlatformParams()
    for scale, nc, ecc, d in SAMPLE:
        (tr,) = [t for t in build_trials([m.name], [scale], [nc], [ecc], [d], 1e-3)]
        p = trial_params(base, tr)
        exc = Excitation(m.dt, table_components(m.ag, scale, d))
        fast = min(simulate(p, exc, dt=1e-3).wall_time_s for _ in range(3))
        ref = simulate(p, exc, solver="reference", dt=1e-3)
        rt = simulate(p, exc, dt=1e-3)
        dev = np.abs(ref.states[:, :3] - rt.states[:, :3]).max()
        print(f"  {scale:g} %, N = {nc}, e = {ecc:g} m, {d:g} deg: reference {ref.wall_time_s:6.2f} s, "
              f"real-time {fast * 1e3:6.1f} ms -> x{ref.wall_time_s / fast:,.0f}  (max |state diff| {dev:.1e})")


if __name__ == "__main__":
    main()
