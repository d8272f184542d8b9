"""Issue 13's targets, in one process: the default study's whole command and the far-field search.

1. The default 640-trial study through ``run_sweep`` with figures, as ``ris-twin sweep`` runs it:
   today's engine (``engine="batch"``: threads over run_batch, whole records: the sweep before
   issue 13) against the lane kernel with the stop 1 s after an impact (the new default) and with
   whole records; statuses and break points compared. Then the whole command (``ris-twin sweep``,
   start-up and figures included) in a subprocess. Targets: < 10 s of trials, < 15 s in all.
2. The same study searched (``--search``, 0.5 %): trials and time.
3. The FEMA P695 far-field set (44 components) x N = 1, 2, 4, 8 x e = 0, 12, 24, 36 cm x 2
   directions with the search (impact and the three acceleration limits). Target < 5 minutes. The
   search's trials cannot run on today's engine in reasonable time, so a random sample of 96 of them
   is run on both and the ratio is printed.

Run: .venv/bin/python bench/bench_ida.py [--skip-far-field]
"""
from __future__ import annotations

import argparse
import os
import random
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from ris_twin.model import PlatformParams
from ris_twin.motion import load_record_set, verteq2
from ris_twin.study.ida import run_ida
from ris_twin.study.runner import run_trials
from ris_twin.study.search import SearchOptions, parse_limit_states
from ris_twin.study.sweep import run_sweep

SCALES = [float(s) for s in range(5, 101, 5)]
CAB, ECC, DIRS = [1, 2, 4, 8], [0.0, 0.12, 0.24, 0.36], [0.0, 90.0]
STATES = parse_limit_states("impact,0.25,0.30,0.33")


def timed(fn):  # type: ignore[no-untyped-def]
    t, c = time.perf_counter(), time.process_time()
    out = fn()
    return time.perf_counter() - t, time.process_time() - c, out


def default_study(tmp: Path) -> None:
    m = verteq2()
    runs = {}
    for label, kw in (("today (batch engine, whole records)", dict(engine="batch", after_impact_s=None)),
                      ("lanes, stop 1 s after impact (default)", dict(engine="lanes", after_impact_s=1.0)),
                      ("lanes, whole records (--full-run)", dict(engine="lanes", after_impact_s=None))):
        wall, cpu, res = timed(lambda kw=kw, label=label: run_sweep(
            [m], SCALES, CAB, ECC, DIRS, tmp / label.split()[0] / str(kw["after_impact_s"]), **kw))
        runs[label] = res
        print(f"  {label:40s}: trials {res.wall_time_s:5.1f} s, with tables and figures {wall:5.1f} s "
              f"({cpu:5.1f} CPU s)")
    ref = runs["today (batch engine, whole records)"]
    t0 = ref.wall_time_s
    for label, res in runs.items():
        same_status = int((res.results["status"].to_numpy() == ref.results["status"].to_numpy()).sum())
        same_break = bool((res.curves["break_scale"].to_numpy() == ref.curves["break_scale"].to_numpy()).all())
        print(f"  {label:40s}: {t0 / res.wall_time_s:4.1f} x today's trials; statuses equal {same_status}/640, "
              f"every break point equal: {same_break}")
    cli = Path(sys.executable).with_name("ris-twin")
    out = tmp / "cli"
    wall, _c, _ = timed(lambda: subprocess.run([str(cli), "sweep", "--out", str(out)], check=True,
                                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
    print(f"  whole `ris-twin sweep` (default study, start-up, tables, 10 figures): {wall:.1f} s (target < 15 s)")
    wall, cpu, res = timed(lambda: run_ida([m], CAB, ECC, DIRS, tmp / "search", opts=SearchOptions(states=STATES)))
    print(f"  the same study searched to 0.5 % (4 limit states): {len(res.results)} trials in "
          f"{res.wall_time_s:.1f} s; with tables, fragility and figures {wall:.1f} s")


def far_field(tmp: Path) -> None:
    motions = load_record_set("fema-p695-far-field")
    n_cfg = len(motions) * len(CAB) * len(ECC) * len(DIRS)
    wall, cpu, res = timed(lambda: run_ida(motions, CAB, ECC, DIRS, tmp / "ff", opts=SearchOptions(states=STATES)))
    caps = res.capacities
    imp = caps[caps["limit_state"] == "impact"]
    print(f"  {len(motions)} components x {len(CAB)} N x {len(ECC)} e x 2 directions = {n_cfg} configurations: "
          f"{len(res.results)} trials ({len(res.results) / n_cfg:.1f} per configuration) in {res.wall_time_s:.1f} s "
          f"of search, {wall:.1f} s in all ({cpu:.0f} CPU s; target < 300 s)")
    print(f"  impact: {int(imp['censored'].sum())} censored, {int(imp['resurrection'].sum())} resurrections; "
          f"acceleration limits reached before the impact: "
          f"{int((caps['capacity_scale'] < caps.groupby(['motion', 'n_cabinets', 'ecc_m', 'direction_deg'])['capacity_scale'].transform('max')).sum())}")
    rng = random.Random(0)
    sample = rng.sample(range(len(res.results)), 96)
    from ris_twin.study.grid import Trial

    rows = res.results.iloc[sample]
    trials = [Trial(r.motion, float(r.scale), int(r.n_cabinets), float(r.ecc_m), float(r.direction_deg), float(r.dt), 1.0)
              for r in rows.itertuples()]
    data = {m.name: (np.asarray(m.ag), m.dt) for m in motions}
    base = PlatformParams()
    got: list[dict] = []
    whole = [Trial(t.motion, t.scale, t.n_cabinets, t.ecc_m, t.direction_deg, t.dt) for t in trials]
    wb, _cb, _ = timed(lambda: run_trials(base, whole, data, got.append, engine="batch"))
    wl, _cl, _ = timed(lambda: run_trials(base, trials, data, lambda _r: None))
    print(f"  96 of its trials alone: today's engine (whole records) {wb:.1f} s, lanes {wl:.1f} s ({wb / wl:.1f} x; "
          f"96 trials spread over {len({(t.n_cabinets, m_dt(data, t)) for t in trials})} lane groups leave the lanes "
          f"half empty); at {wb / 96 * 1e3:.0f} ms a trial, today's engine would take about "
          f"{len(res.results) * wb / 96 / 60:.0f} min for the search's {len(res.results)} trials")


def m_dt(data, t):  # type: ignore[no-untyped-def]
    """A trial's record sample interval (its lane group, with N)."""
    return data[t.motion][1]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--skip-far-field", action="store_true", help="only the default study (~1 min)")
    args = ap.parse_args()
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}")
    with tempfile.TemporaryDirectory() as d:
        print("default 640-trial study (VERTEQ-II-like record, dt 2 ms):")
        default_study(Path(d))
        if not args.skip_far_field:
            print("FEMA P695 far-field set, searched (0.5 %):")
            far_field(Path(d))


if __name__ == "__main__":
    main()
