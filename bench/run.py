"""make bench: speed of the model core, measured in one process (no timed tests anywhere).

Prints
* the real-time stepper's real-time factor (simulated s per wall s) at a 4096-Hz input, N = 1 and 8;
* its speed-up over the reference solver (DOP853) on the same 30-s record;
* the wall time of a whole ``ris-twin simulate`` of the 30-s record for N = 1 (start-up included,
  compiled kernels cached on disk), and of the other bench scripts found in bench/.
"""
from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path


from ris_twin.model import Excitation, RealTimeStepper, load_preset, simulate
from ris_twin.motion import components, verteq2

HERE = Path(__file__).resolve().parent


def best_of(fn, n=3):  # type: ignore[no-untyped-def]
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> int:
    motion = verteq2()
    print(f"record: {motion.name}, {motion.duration:.1f} s, PGA {motion.pga_g:.2f} g; cores: {os.cpu_count()}")
    rates = {}
    for preset in ("single", "ganged8"):
        p = load_preset(preset)
        ag = components(motion.resampled(1 / 4096).ag, 90.0)
        RealTimeStepper(p, 1 / 4096).advance(ag[:8])  # load the compiled kernel
        wall = best_of(lambda: RealTimeStepper(p, 1 / 4096).advance(ag))
        rates[preset] = motion.duration / wall
        print(f"real-time stepper, N = {p.n_cabinets}, 4096 Hz: {rates[preset]:8.1f} x real time "
              f"({wall * 1e3:.0f} ms for {motion.duration:.0f} s; target {'250' if p.n_cabinets == 1 else '60'} x)")
    p = load_preset("single")
    exc = Excitation(motion.dt, components(motion.ag, 90.0))
    rt = best_of(lambda: simulate(p, exc, solver="realtime", dt=1e-3))
    ref = best_of(lambda: simulate(p, exc, solver="reference", dt=1e-3), n=1)
    print(f"same 30-s record, N = 1, dt 1 ms: realtime {rt * 1e3:.0f} ms, reference {ref:.2f} s "
          f"-> speed-up {ref / rt:.0f} x")
    cli = Path(sys.executable).with_name("ris-twin")
    cmd = [str(cli), "simulate", "--preset", "single", "--motion", "verteq2", "--direction", "side-to-side",
           "--quiet", "--json", os.devnull]
    subprocess.run(cmd, check=True)  # warm the on-disk caches
    whole = best_of(lambda: subprocess.run(cmd, check=True), n=3)
    print(f"whole `ris-twin simulate` of the 30-s record, N = 1: {whole:.2f} s (target < 1.5 s)")
    # bench_pipeline.py (the live pipeline over 10 minutes of input, ~30 min) runs on its own; bench_udp.py
    # runs here for 1 minute per format (its default and the README's figures: 10 minutes, ~22 min)
    args = {"bench_udp.py": ["--minutes", "1"]}
    for extra in sorted(p for p in HERE.glob("bench_*.py") if p.name != "bench_pipeline.py"):
        print(f"\n--- {extra.name}")
        subprocess.run([sys.executable, str(extra), *args.get(extra.name, [])], check=False)
    return 0


if __name__ == "__main__":
    sys.exit(main())
