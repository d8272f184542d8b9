#!/usr/bin/env python3
"""Regenerate the VERTEQ-II-like Zone 4 record ``ris_twin/data/verteq2_like.csv``.

    python tools/make_verteq2.py --seed 2 --out ris_twin/data/verteq2_like.csv \
        --plot docs/img/verteq2_spectrum.png

The CSV is byte-identical for the same seed (and numpy/pyrotd). Prints the achieved numbers and
exits with status 1 if the record misses the GR-63 Zone 4 criteria or the table limits.
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

try:
    import ris_twin  # noqa: F401
except ImportError:  # run from a checkout without `pip install -e .`
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np

from ris_twin.motion import G, GroundMotion, check_rrs, load_rrs, read_csv, response_spectrum
from ris_twin.motion.synthetic import SyntheticParams, make_verteq2_like, write_csv

PEAK_DISP_LIMIT = 0.15  # m, table stroke used for the record (thesis: 130 mm for VERTEQ-II)


def plot(motion: GroundMotion, path: Path) -> None:
    """TRS vs RRS (with the 1.3 x band) and the acceleration, velocity, displacement histories."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rrs = load_rrs()
    f = np.geomspace(0.3, 50.0, 400)
    trs = response_spectrum(motion, f)
    fig = plt.figure(figsize=(11, 7.5), layout="constrained")
    grid = fig.add_gridspec(3, 2)
    ax = fig.add_subplot(grid[:, 0])
    ax.loglog(f, trs, label="TRS (2 % damping)", color="C0")
    ax.loglog(rrs.freqs_hz, rrs.accel_g, "k-", lw=2, label="GR-63 Zone 4 RRS")
    band = (f >= 1.0) & (f <= 7.0)
    ax.loglog(f[band], 1.3 * rrs.at(f[band]), "k--", lw=1, label="1.3 x RRS (1-7 Hz)")
    ax.axvspan(1.0, 50.0, color="0.93", zorder=0)
    ax.set(xlabel="frequency [Hz]", ylabel="spectral acceleration [g]", ylim=(0.1, 10),
           title=f"{motion.name}: TRS vs RRS")
    ax.grid(True, which="both", lw=0.3)
    ax.legend(loc="lower center")
    series = ((motion.ag / G, "acceleration [g]"), (motion.velocity(), "velocity [m/s]"),
              (motion.displacement(), "displacement [m]"))
    for k, (y, label) in enumerate(series):
        axk = fig.add_subplot(grid[k, 1])
        axk.plot(motion.t, y, lw=0.6)
        axk.set(ylabel=label)
        axk.grid(True, lw=0.3)
    axk.set(xlabel="time [s]")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=SyntheticParams().seed)
    ap.add_argument("--out", type=Path, required=True, help="CSV to write (t,ag_g)")
    ap.add_argument("--plot", type=Path, help="PNG with TRS/RRS and the histories")
    args = ap.parse_args(argv)
    params = dataclasses.replace(SyntheticParams(), seed=args.seed)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_csv(make_verteq2_like(params), args.out)
    motion = read_csv(args.out)  # report what was shipped, after rounding to the CSV digits
    chk = check_rrs(motion)
    d, v = motion.displacement(), motion.velocity()
    print(f"wrote {args.out}: {motion.n} samples, dt = {motion.dt:g} s, {motion.duration:g} s")
    print(f"PGA = {motion.pga_g:.4f} g, peak velocity = {np.abs(v).max():.4f} m/s, "
          f"peak displacement = {np.abs(d).max():.4f} m")
    print(f"final velocity = {v[-1]:.2e} m/s, final displacement = {d[-1]:.2e} m")
    print(f"min TRS/RRS 1-50 Hz = {chk.min_ratio:.4f} at {chk.min_ratio_hz:.2f} Hz; "
          f"max TRS/RRS 1-7 Hz = {chk.max_ratio_low:.4f} at {chk.max_ratio_low_hz:.2f} Hz "
          f"({chk.n_freqs} frequencies)")
    if args.plot:
        plot(motion, args.plot)
        print(f"wrote {args.plot}")
    ok = chk.passed and np.abs(d).max() <= PEAK_DISP_LIMIT
    if not ok:
        print("FAILED: the record misses the GR-63 Zone 4 criteria or the table stroke",
              file=sys.stderr)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
