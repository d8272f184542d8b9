"""``ris-twin view`` and ``ris-twin analyze``: argument definitions and runners (the only printing code of viz).

Exit codes: 0 done, 1 the bag could not be used, 2 the bag lacks needed topics (or bad options).
"""
from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path

from ris_twin import limits
from ris_twin.errors import RisTwinError
from ris_twin.viz.errors import MissingTopicsError

__all__ = ["add_analyze_arguments", "add_view_arguments", "run_analyze_cli", "run_view_cli"]


def add_view_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``ris-twin view BAG.mcap [-o RUN.rrd] [--spawn]``."""
    parser.add_argument("bag", help="bag: a .mcap file or a rosbag2 directory")
    parser.add_argument("-o", "--output", help="the .rrd to write (default: BAG with suffix .rrd)")
    parser.add_argument("--spawn", action="store_true", help="also open it in the Rerun viewer")
    parser.add_argument("--scene-rate", type=limits.SCENE_RATE, default=30.0,
                        help="3D frames per second of test time, in (0, 1000] (default 30)")
    parser.add_argument("--series-rate", type=limits.SERIES_RATE, default=1024.0,
                        help="peak-preserving decimation of the time series to about this rate [Hz], in "
                             "[0, 100000]; 0 = every sample (default 1024)")
    parser.add_argument("--window", type=float, default=20.0,
                        help="seconds of test time read and logged at once: memory is one window, not the log (default 20)")


def add_analyze_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``ris-twin analyze BAG.mcap [--twin] [--out DIR]``."""
    parser.add_argument("bag", help="bag: a .mcap file or a rosbag2 directory")
    parser.add_argument("--twin", action="store_true",
                        help="replay the table motion through the model and compare measured vs predicted")
    parser.add_argument("--out", help="output directory (default: BAG_analysis next to the bag)")


def _fail(exc: RisTwinError) -> int:
    print(f"error: {exc}", file=sys.stderr)
    return 2 if isinstance(exc, MissingTopicsError) else 1


class _Warnings(logging.Handler):
    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.seen = False

    def emit(self, record: logging.LogRecord) -> None:
        self.seen = True


def run_view_cli(args: argparse.Namespace) -> int:
    """Convert the bag to a Rerun recording and print the command that opens it."""
    from ris_twin.viz.rerun_scene import bag_to_rrd

    try:
        rep = bag_to_rrd(args.bag, args.output, spawn=args.spawn, scene_rate_hz=args.scene_rate,
                         series_rate_hz=args.series_rate, window_s=args.window)
    except RisTwinError as exc:
        return _fail(exc)
    for w in rep.warnings:
        print(f"warning: {w}", file=sys.stderr)
    print(f"wrote {rep.rrd_path}: {rep.samples} samples, {rep.frames} 3D frames, {rep.alarms} alarm rows, "
          f"{rep.impacts} impacts, {rep.seconds:.2f} s")
    print(f"{'opened in the viewer; reopen with' if args.spawn else 'open it with'}: {rep.open_command}")
    return 0


def run_analyze_cli(args: argparse.Namespace) -> int:
    """Analyse the bag; write DIR/report.md, report.json and figures; print a short summary."""
    from ris_twin.viz.analysis import analyze_run
    from ris_twin.viz.report import write_report
    from ris_twin.twin.recorded import load_run

    start = time.perf_counter()
    out = Path(args.out) if args.out else Path(args.bag).with_name(Path(args.bag).stem + "_analysis")
    try:
        run = load_run(args.bag, purpose="ris-twin analyze")
        res = analyze_run(run, replay=args.twin)
        files = write_report(res, out, run.params.gravity)
    except RisTwinError as exc:
        return _fail(exc)
    s = res.summary
    for w in s["warnings"]:
        print(f"warning: {w} (analysed up to the cut)", file=sys.stderr)
    for k, p in s["peaks"].items():
        th = "n/a" if p["theta_rad"] is None else f"{p['theta_rad']:.4f}"
        print(f"{k:9s} u_long {100 * (p['u_long_m'] or 0):.2f} cm, u_trans {100 * (p['u_trans_m'] or 0):.2f} cm, "
              f"a_long {p['a_long_g'] or 0:.3f} g, theta {th} rad")
    fr = s.get("free_response")
    if fr and fr["period_s"] is not None:
        print(f"free response ({fr['source']}): T = {fr['period_s']:.3f} s, zeta = {100 * fr['damping_ratio']:.2f} %")
    print(f"alarms raised: {', '.join(s['alarms_raised']) or 'none'}")
    print(f"wrote {', '.join(str(f) for f in files)} in {time.perf_counter() - start:.2f} s")
    return 0
