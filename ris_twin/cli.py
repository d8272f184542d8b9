"""The ``ris-twin`` command: simulate, live, sweep, calibrate, view, analyze, bag, demo.

The only module (with the node mains) that writes to stdout.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

from ris_twin import limits
from ris_twin.errors import RisTwinError, RisTwinWarning

__all__ = [
    "add_force_argument",
    "add_model_arguments",
    "main",
    "motion_from_args",
    "params_from_args",
    "platform_options",
    "refuse_pga",
]

_START = time.perf_counter()


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors: ``ris-twin live: error: argument --scale: ...`` (exit 2, no usage block)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def add_model_arguments(p: argparse.ArgumentParser) -> None:
    """The platform and motion options shared by simulate and live."""
    g = p.add_argument_group("platform (a preset, then overrides)")
    g.add_argument("--preset", default=None, help="msg_config/presets/NAME.yaml or a path (default single)")
    g.add_argument("--cabinets", type=limits.CABINETS, help="number of ganged cabinets N (1..16)")
    g.add_argument("--ecc-x", type=float, help="mass eccentricity e_x along X_t [m]")
    g.add_argument("--ecc-y", type=float, help="mass eccentricity e_y along Y_t [m]")
    g.add_argument("--mass", type=limits.MASS, help="cabinet mass m [kg] in [1, 1e5] (default 720)")
    g.add_argument("--damping", choices=["calibrated", "theoretical", "none", "rolling"],
                   help="ball damping: eq 5.5 (calibrated), eq 4.14 (theoretical), none, rolling (elastomer-lined "
                        "dishes, docs/damping.md; the lined dish's bowl too: --preset single_damped)")
    m = p.add_argument_group("ground motion")
    m.add_argument("--motion", default="verteq2",
                   help="pulse[:disp=0.15,vel=0.75] | verteq2 | file:PATH.AT2|.csv (default verteq2)")
    m.add_argument("--scale", type=limits.SCALE, default=100.0, help="scaling [%%] in (0, 1000] (default 100)")
    m.add_argument("--direction", default="side-to-side",
                   help="front-to-back (0 deg, along Y_t) | side-to-side (90 deg, along X_t) | DEG")
    m.add_argument("--duration", type=limits.DURATION,
                   help="simulated time [s] in (0, 1e5] (default: the record's length)")
    add_force_argument(m)


def add_force_argument(p: argparse.ArgumentParser | argparse._ArgumentGroup) -> None:
    """``--force``: run a scaled PGA above limits.MAX_PGA_G (simulate, live, sweep)."""
    p.add_argument("--force", action="store_true",
                   help=f"run even when the scaled PGA exceeds {limits.MAX_PGA_G:g} g (beyond any shake table)")


def refuse_pga(args: argparse.Namespace, motion, option: str = "--scale",  # type: ignore[no-untyped-def]
               scales: Sequence[float] | None = None) -> bool:
    """Print the one-line refusal of a scaled PGA above limits.MAX_PGA_G without --force; True if refused."""
    for scale in (args.scale,) if scales is None else scales:
        why = limits.check_pga(motion.pga_g, scale, force=args.force, option=option, motion=motion.name)
        if why:
            print(f"ris-twin {args.command}: error: {why}", file=sys.stderr)
            return True
    return False


def params_from_args(args: argparse.Namespace):  # type: ignore[no-untyped-def]
    """PlatformParams from --preset and the overrides."""
    from ris_twin.model import DampingParams, load_preset

    params = load_preset(args.preset or "single")
    changes = {}
    if args.cabinets is not None:
        changes["n_cabinets"] = args.cabinets
    if args.ecc_x is not None:
        changes["ecc_x"] = args.ecc_x
    if args.ecc_y is not None:
        changes["ecc_y"] = args.ecc_y
    if args.mass is not None:
        changes["cabinet_mass"] = args.mass
    if args.damping is not None:
        changes["damping"] = DampingParams.for_model(args.damping)
    return params.replace(**changes) if changes else params


def platform_options(args: argparse.Namespace) -> list[str]:
    """The platform options given on the command line (a replay twins the bag's platform unless one is)."""
    names = {"preset": "--preset", "cabinets": "--cabinets", "ecc_x": "--ecc-x", "ecc_y": "--ecc-y", "mass": "--mass",
             "damping": "--damping"}
    return [opt for key, opt in names.items() if getattr(args, key, None) is not None]


def motion_from_args(args: argparse.Namespace):  # type: ignore[no-untyped-def]
    """(GroundMotion, direction_deg) from --motion and --direction."""
    from ris_twin.motion import load_motion, parse_direction

    return load_motion(args.motion), parse_direction(args.direction)


def _print_summary(s: dict, out: dict[str, str]) -> None:
    imp = (f"yes, at {s['impact_time_s']:.3f} s (bearing {s['impact_bearing']}, {s['impact_bowl']} bowl's lip, "
           f"cabinet {s['impact_cabinet']})") if s["impact"] else "no"
    per = "n/a (fewer than one free cycle)" if s["period_s"] is None else \
        f"{s['period_s']:.3f} s, damping ratio {100 * s['damping_ratio']:.2f} %"
    print(f"{s['motion']} at {s['scale_percent']:g} % ({s['pga_g']:.3f} g PGA), {s['direction_deg']:g} deg, "
          f"N = {s['n_cabinets']}, e = ({s['ecc_m'][0]:g}, {s['ecc_m'][1]:g}) m, solver {s['solver']}")
    print(f"  a_max   {s['a_max_g']:.3f} g        (eq 5.7; 0.25 operational / 0.30 allowable / 0.33 impact load)")
    print(f"  d_max   {100 * s['d_max_m']:.2f} cm     (eq 5.8; capacity 18 cm)")
    print(f"  theta   {s['theta_max_rad']:.4f} rad   ({s['theta_max_rad'] * 57.29578:.2f} deg)")
    print(f"  impact  {imp}")
    print(f"  free response: period {per}")
    print(f"  wall time {s['wall_time_s']:.2f} s (integration {s['integration_wall_time_s']:.3f} s)")
    for k, v in out.items():
        print(f"  {k}: {v}")


def cmd_simulate(args: argparse.Namespace) -> int:
    from ris_twin import simulation

    params = params_from_args(args)
    motion, direction = motion_from_args(args)
    if refuse_pga(args, motion):
        return 2
    res = simulation.run(params, motion, direction_deg=direction, scale_percent=args.scale, solver=args.solver,
                         dt=args.dt, duration=args.duration)
    out: dict[str, str] = {}
    if args.csv:
        simulation.write_trajectory(args.csv, res)
        out["trajectory"] = str(args.csv)
    if args.plot:
        from ris_twin.viz.figures import plot_run

        plot_run(res, args.plot)
        out["figure"] = str(args.plot)
    summary = simulation.summary_dict(res, solver=args.solver, wall_time_s=time.perf_counter() - _START)
    if args.json:
        simulation.write_summary(args.json, summary)
        out["summary"] = str(args.json)
    if not args.quiet:
        _print_summary(summary, out)
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    """The main job on the bundled default, live: single cabinet, e = (0, 0.122) m, side-to-side,
    VERTEQ-II-like record at 100 %, real time at 4096 Hz, with the impact forecast: table_source -> twin
    -> recorder (and the viewer's markers), then the
    Rerun recording and the analysis report of the log."""
    from ris_twin.model import load_preset
    from ris_twin.nodes.live import run_live

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    params = load_preset("single")
    print(f"ris_twin demo: single cabinet (N = 1, m = {params.cabinet_mass:g} kg, e = (0, 0.122) m), "
          f"side-to-side, VERTEQ-II-like record at 100 %, {'real time' if args.rate == 1 else 'rate max'} "
          f"at 4096 Hz with lab sensor noise, with the impact forecast (3-s horizon)\n", flush=True)
    live = argparse.Namespace(replay=None, rate=args.rate, block_ms=15.625, out=str(out), sample_rate=4096.0,
                              noise="lab", name="demo_verteq2_100pct_side-to-side", single_process=False,
                              quiet=False, motion="verteq2", direction="side-to-side",
                              forecast=True, horizon=3.0, forecast_margin=0.005, forecast_source="estimated",
                              drive="", drive_scale=math.nan, drive_direction="", drive_offset=0.0)
    code = run_live(live, params=params, motion="verteq2", direction_deg=90.0, scale_percent=100.0, duration=None)
    bag = out / f"{live.name}.mcap"
    if code != 0 or not bag.is_file():
        print(f"demo: the live run failed (exit {code})", file=sys.stderr)
        return code or 1
    from ris_twin.viz import (
        add_analyze_arguments,
        add_view_arguments,
        run_analyze_cli,
        run_view_cli,
    )

    rrd, report = bag.with_suffix(".rrd"), out / "report"
    print("\nRerun recording of the log:", flush=True)
    view = argparse.ArgumentParser(prog="ris-twin view")
    add_view_arguments(view)
    code = run_view_cli(view.parse_args([str(bag), "-o", str(rrd)]))
    print("\nanalysis (measured vs predicted):", flush=True)
    analyze = argparse.ArgumentParser(prog="ris-twin analyze")
    add_analyze_arguments(analyze)
    code = code or run_analyze_cli(analyze.parse_args([str(bag), "--twin", "--out", str(report)]))
    print("\ndemo outputs:")
    print(f"  MCAP log          {bag}   (ros2 bag info / Foxglove / rerun {bag})")
    print(f"  Rerun recording   {rrd}   (open it: rerun {rrd})")
    print(f"  report            {report / 'report.md'}")
    print(f"all under {out.resolve()}/")
    return code


def cmd_bag(args: argparse.Namespace) -> int:
    from ris_twin.io import open_bag, recover_bag

    if args.bag_command == "recover":
        report = recover_bag(args.src, args.out)
        print(report.summary())
        return 0
    from ris_twin.twin.run_status import read_run_status

    with open_bag(args.path, strict=False) as bag:
        for name, info in sorted(bag.topics().items()):
            print(f"{name:32s} {info.type:40s} {info.count:8d}")
    st = read_run_status(args.path)
    print(f"run status: {st.status} ({st.reason})" if st else
          "run status: none (a bag from before the end-of-run marker, or its recorder was SIGKILLed)")
    return 0


# Commands whose options live with their subpackage: (help, module, add-arguments, run); imported only
# when chosen, so that `ris-twin simulate` does not pay for pandas, dask, rerun or rclpy.
_LAZY = {
    "sweep": ("parametric study (thesis Ch. 5.5.3), local or on Dask", "ris_twin.study", "add_sweep_arguments",
              "run_sweep_cli"),
    "calibrate": ("fit bowl slope, radius and damping to a pulse free response", "ris_twin.study",
                  "add_calibrate_arguments", "run_calibrate_cli"),
    "view": ("MCAP log -> Rerun recording", "ris_twin.viz", "add_view_arguments", "run_view_cli"),
    "analyze": ("MCAP log -> report (peaks, Table 3.1, measured vs predicted)", "ris_twin.viz",
                "add_analyze_arguments", "run_analyze_cli"),
    "import": ("recorded lab test (MAT-file, CSV) + channel map -> MCAP bag in the topic contract",
               "ris_twin.daq.cli_import", "add_import_arguments", "run_import_cli"),
    "daq-send": ("stand in for the lab's Simulink model: send a test as UDP datagrams", "ris_twin.daq.cli_send",
                 "add_daq_send_arguments", "run_daq_send_cli"),
}


def _lazy(name: str):  # type: ignore[no-untyped-def]
    import importlib

    _help, module, add, run = _LAZY[name]
    mod = importlib.import_module(module)
    return getattr(mod, add), getattr(mod, run)


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    parser = _Parser(prog="ris-twin", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    s = sub.add_parser("simulate", help="run the RIS model on one ground motion")
    add_model_arguments(s)
    s.add_argument("--solver", choices=["realtime", "reference"], default="realtime")
    s.add_argument("--dt", type=limits.DT, default=1e-3,
                   help="output grid / real-time step [s] in (0, 0.05] (default 0.001)")
    s.add_argument("--json", type=Path, help="write SUMMARY.json")
    s.add_argument("--csv", type=Path, help="write TRAJ.csv")
    s.add_argument("--plot", type=Path, help="write the four-panel figure (PNG)")
    s.add_argument("--quiet", action="store_true", help="no summary on stdout")
    s.set_defaults(func=cmd_simulate)

    live = sub.add_parser("live", help="the live digital twin: table_source -> twin -> recorder (ROS 2)")
    if command == "live":
        from ris_twin.nodes.live import add_live_arguments

        add_model_arguments(live)
        add_live_arguments(live)
    live.set_defaults(func=cmd_live, _error=live.error)

    for name, (text, _m, _a, _r) in _LAZY.items():
        p = sub.add_parser(name, help=text)
        if command == name:
            add, run = _lazy(name)
            add(p)
            if name == "sweep":
                add_force_argument(p)
                run = _sweep_pga_first(run)
            p.set_defaults(func=run)

    b = sub.add_parser("bag", help="MCAP log tools: info, recover")
    bsub = b.add_subparsers(dest="bag_command", required=True)
    bi = bsub.add_parser("info", help="topics, types and message counts")
    bi.add_argument("path")
    br = bsub.add_parser("recover", help="make a valid MCAP of a file cut short (killed recorder)")
    br.add_argument("src")
    br.add_argument("--out", help="output file (default SRC with .recovered.mcap)")
    b.set_defaults(func=cmd_bag)

    d = sub.add_parser("demo", help="the bundled default end to end (live, real time)")
    d.add_argument("--out", default="out", help="output folder (default out/)")
    d.add_argument("--rate", type=limits.DEMO_RATE, default=1.0,
                   help="speed factor in [0, 1000]: 1 = real time (default); 0 = as fast as possible")
    d.set_defaults(func=cmd_demo)
    return parser


def _sweep_pga_first(run):  # type: ignore[no-untyped-def]
    """``sweep``'s entry point behind the scaled-PGA refusal of simulate and live (every motion at its
    largest scale); a spec that does not parse is left to the sweep to report."""

    def checked(args: argparse.Namespace) -> int:
        from ris_twin.study import load_motions, parse_scales

        try:
            scales, motions = parse_scales(args.scales), load_motions(args.motion)
        except RisTwinError:
            return int(run(args))
        top = ("--scale-max", [args.scale_max]) if getattr(args, "search", False) else ("--scales", [max(scales)])
        if any(refuse_pga(args, m, *top) for m in motions):
            return 2
        args.loaded_motions = motions  # the sweep takes them instead of loading the records again
        return int(run(args))

    return checked


def _show_warning(message, category, filename, lineno, file=None, line=None):  # type: ignore[no-untyped-def]
    """ris_twin's warnings as ``ris-twin COMMAND: warning: ...`` (one line); others as Python shows them."""
    if issubclass(category, RisTwinWarning):
        print(f"ris-twin {_COMMAND[0]}: warning: {' '.join(str(message).split())}", file=sys.stderr)
    else:
        _PY_SHOW(message, category, filename, lineno, file, line)


_COMMAND = ["?"]
_PY_SHOW = warnings.showwarning


def cmd_live(args: argparse.Namespace) -> int:
    from ris_twin.nodes.live import run_live

    params = params_from_args(args)
    motion, direction = motion_from_args(args)  # a bad record fails here, before any node starts
    if refuse_pga(args, motion):
        return 2
    # the spec as the user gave it (not the loaded record): test_info names it (see _node_params)
    return int(run_live(args, params=params, motion=args.motion, direction_deg=direction, scale_percent=args.scale,
                        duration=args.duration))


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    command = next((a for a in argv if not a.startswith("-")), None)
    parser = build_parser(command)
    args = parser.parse_args(argv)
    _COMMAND[0] = args.command
    warnings.showwarning = _show_warning
    if args.command == "live":
        why = limits.check_block(args.block_ms, args.sample_rate)
        if why:
            args._error(f"argument --block-ms: {why}")
    try:
        return int(args.func(args))
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # `ris-twin bag info x.mcap | head`
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except (RisTwinError, OSError) as exc:  # bad input or a file that cannot be read/written: one line
        print(f"ris-twin {args.command}: error: {_one_line(exc)}", file=sys.stderr)
        return 2


def _one_line(exc: BaseException) -> str:
    """The error as one line (an OSError names its file)."""
    if isinstance(exc, OSError) and exc.filename is not None and exc.strerror:
        text = f"{exc.filename}: {exc.strerror}"
    else:
        text = str(exc) or type(exc).__name__
    return " ".join(text.split())


if __name__ == "__main__":
    sys.exit(main())
