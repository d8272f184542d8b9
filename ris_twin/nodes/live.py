"""``ris-twin live``: table source, twin, recorder and viewer on ROS 2, as four processes or in one.

The CLI parses the model and motion options and calls :func:`run_live`; this module adds the live
options (:func:`add_live_arguments`), starts the nodes, prints alarms as they are raised and a
summary at the end, and leaves ``OUT/<run>.mcap`` with the inputs and every twin output.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import re
import signal
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import rclpy
from rclpy.context import Context
from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor

from ris_twin import limits
from ris_twin.errors import RisTwinError
from ris_twin.io.dds import PROFILE_ENV
from ris_twin.model import response
from ris_twin.motion.synthetic import write_csv
from ris_twin.twin.test_info import parse_info, platform_dict
from ris_twin.nodes._procs import Child, live_env, write_params
from ris_twin.nodes._record import absolute_spec, direction_text, spec_base
from ris_twin.nodes._runner import RunnerNode, probe_domain
from ris_twin.twin.run_identity import new_id

if TYPE_CHECKING:
    from ris_twin.model import PlatformParams
    from ris_twin.motion import GroundMotion

__all__ = ["LiveError", "add_live_arguments", "run_live"]


class LiveError(RisTwinError):
    """ris-twin live cannot run (a busy domain, ...)."""


def _echo(text: str) -> None:
    print(text, flush=True)  # noqa: T201 - the CLI's voice


def _rate(text: str) -> float:
    if text.strip().lower() in ("max", "0"):
        return 0.0
    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if not (math.isfinite(v) and 0 < v <= 1000):  # noqa: PLR2004
        raise argparse.ArgumentTypeError(f"--rate {text}: must be a speed factor in (0, 1000] or max (or 0)")
    return v


def add_live_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``ris-twin live`` beyond the model/motion ones of ``simulate``."""
    g = parser.add_argument_group("live (ROS 2)")
    g.add_argument("--replay", metavar="BAG.mcap", help="replay the inputs of a bag instead of simulating")
    g.add_argument("--rate", type=_rate, default=1.0, metavar="FACTOR|max",
                   help="speed: 1 = real time (default), 2 = twice as fast, max = as fast as the twin keeps up")
    g.add_argument("--block-ms", type=limits.BLOCK_MS, default=15.625, metavar="MS",
                   help="samples per published block as a duration, at least one sample and at most 10 s "
                        "(default 15.625 ms = 64 samples at 4096 Hz)")
    g.add_argument("--out", default="out", metavar="DIR", help="folder of the recorded bag (default out)")
    g.add_argument("--sample-rate", type=limits.SAMPLE_RATE, default=4096.0, metavar="HZ",
                   help="simulated DAQ rate = integration rate, in [20, 100000] Hz (default 4096 Hz, the thesis' DAQ)")
    g.add_argument("--noise", choices=sorted(NOISE_LEVELS), default="none",
                   help="sensor noise of a simulated test: none, or lab (LVDT 0.05 mm, string pots 0.2 mm, "
                        "accelerometers 0.02 m/s^2 rms)")
    g.add_argument("--name", help="run name (default: motion_scale_direction_timestamp)")
    g.add_argument("--single-process", action="store_true", help="run the nodes in this process")
    g.add_argument("--quiet", action="store_true", help="print only the summary (no alarms, no live status)")
    g.add_argument("--view", nargs="?", const="spawn", default=None, type=_view, metavar="spawn|web|URL",
                   help="stream the scene and plots to Rerun while the test runs: spawn (native viewer, the default "
                        "of a bare --view), web (web viewer on 127.0.0.1; the URL is printed) or the URL of an open "
                        "viewer (rerun+http://HOST:PORT/proxy)")
    g.add_argument("--view-save", metavar="RUN.rrd", type=_rrd, default=None,
                   help="also save the live Rerun stream to this file (works without --view)")
    f = parser.add_argument_group("impact forecast (docs/forecast.md)")
    f.add_argument("--forecast", action="store_true",
                   help="look ahead: 20 times a second, integrate the rest of the drive from the estimated state and "
                        "warn (impact_forecast) when a ball will come within --forecast-margin of a lip")
    f.add_argument("--horizon", type=_span("--horizon", 0.1, 30.0), default=3.0, metavar="S",
                   help="how far each forecast looks ahead, in [0.1, 30] s (default 3)")
    f.add_argument("--forecast-margin", type=_span("--forecast-margin", 0.0, 0.05), default=0.005, metavar="M",
                   help="warn when a forecast ball comes within this of the lip, in [0, 0.05] m (default 0.005)")
    f.add_argument("--forecast-source", choices=("estimated", "open_loop"), default="estimated",
                   help="the forecast's start: estimated (the model corrected by the string pots; default) or "
                        "open_loop (the twin's own state)")
    f.add_argument("--drive", metavar="SPEC", default="",
                   help="the table's command for the forecast (file:PATH, verteq2, pulse, ...); default: the motion the "
                        "run's test_info names (a simulated test's own motion, a replayed bag's recorded one)")
    f.add_argument("--drive-scale", type=_span("--drive-scale", 0.0, 1000.0), default=math.nan, metavar="P",
                   help="the drive's scale in %% (default: the run's)")
    f.add_argument("--drive-direction", default="", metavar="D",
                   help="the drive's direction, a name or degrees (default: the run's)")
    f.add_argument("--drive-offset", type=_span("--drive-offset", -1e6, 1e6), default=0.0, metavar="S",
                   help="the sample stamp at which the drive's t = 0 plays (s, default 0)")
    d = parser.add_argument_group("the lab's DAQ (--source udp)")
    d.add_argument("--source", choices=("table", "udp"), default="table",
                   help="table: table_source simulates the motion or replays --replay (default); udp: udp_source "
                        "takes the DAQ's Simulink datagrams (the motion options only label the test)")
    d.add_argument("--udp-port", type=_port, default=25000, metavar="PORT", help="UDP port the DAQ sends to "
                   "(default 25000)")
    d.add_argument("--udp-bind", default="127.0.0.1", metavar="ADDR",
                   help="address the socket binds to (default 127.0.0.1; the lab NIC's address is an explicit choice)")
    d.add_argument("--map", dest="udp_map", metavar="MAP.yaml",
                   help="channel map (default msg_config/daq/thesis_11ch.yaml, the thesis' 11 channels)")
    d.add_argument("--udp-idle-end", type=_idle, default=5.0, metavar="S",
                   help="the run ends after this long without a datagram once streaming started (default 5 s; 0 = "
                        "until Ctrl-C)")


def _span(option: str, lo: float, hi: float) -> Any:
    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            v = math.nan
        if not (math.isfinite(v) and lo <= v <= hi):
            raise argparse.ArgumentTypeError(f"{option} {text}: must be a number in [{lo:g}, {hi:g}]")
        return v
    return parse


def _platform_override(args: argparse.Namespace) -> list[str]:
    """A replay's platform options given explicitly (they override the bag's recorded platform)."""
    from ris_twin.cli import platform_options

    return platform_options(args) if getattr(args, "replay", None) else []


def _forecast_params(args: argparse.Namespace) -> dict[str, Any]:
    """The twin's forecast parameters from ``--forecast`` and its options (none without it)."""
    if not getattr(args, "forecast", False):
        return {}
    if args.drive_direction:
        from ris_twin.motion import parse_direction

        parse_direction(args.drive_direction, "--drive-direction")
    if getattr(args, "source", "table") == "udp" and not args.drive:
        raise LiveError("--drive", "", "--forecast with --source udp needs the table's command: --drive file:PATH "
                                       "(the DAQ's datagrams carry what the table did, not what it will do)")
    if args.drive:  # a drive that does not load is refused here, in one line, not in the twin's log
        from ris_twin.motion import load_motion

        try:
            load_motion(args.drive)
        except (RisTwinError, OSError, ValueError) as exc:
            raise LiveError("--drive", args.drive, f"does not load: {exc}") from None
    return {"forecast": True, "forecast_horizon_s": float(args.horizon), "forecast_margin_m": float(args.forecast_margin),
            "forecast_source": args.forecast_source, "drive": args.drive, "drive_scale_percent": float(args.drive_scale),
            "drive_direction": args.drive_direction, "drive_offset_s": float(args.drive_offset)}


def _port(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        v = -1
    if not 1 <= v <= 65535:  # noqa: PLR2004
        raise argparse.ArgumentTypeError(f"--udp-port {text}: must be an integer in [1, 65535]")
    return v


def _idle(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if not (math.isfinite(v) and 0 <= v <= 1e6):  # noqa: PLR2004
        raise argparse.ArgumentTypeError(f"--udp-idle-end {text}: must be a number of seconds in [0, 1e6]")
    return v


def _view(text: str) -> str:
    from ris_twin.viz.errors import VizError
    from ris_twin.viz.live_stream import parse_view

    try:
        parse_view(text)
    except VizError as exc:
        raise argparse.ArgumentTypeError(f"--view {text}: {exc.rule}") from None
    return text


def _rrd(text: str) -> str:
    if not text.endswith(".rrd"):
        raise argparse.ArgumentTypeError(f"--view-save {text}: must be a path ending in .rrd")
    return text


NOISE_LEVELS = {
    "none": {"lvdt_noise_m": 0.0, "string_pot_noise_m": 0.0, "accel_noise": 0.0},
    # rms noise of the thesis' instruments as a lab would see them (typical data-sheet orders)
    "lab": {"lvdt_noise_m": 5e-5, "string_pot_noise_m": 2e-4, "accel_noise": 0.02},
}


def _run_name(motion: GroundMotion | str, scale: float, deg: float, replay: str | None) -> str:
    base = Path(replay).stem if replay else (spec_base(motion) if isinstance(motion, str) else
                                             motion.name or "motion")
    raw = f"{base}_{scale:g}pct_{deg:g}deg_{time.strftime('%Y%m%d_%H%M%S')}"
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", raw)


def _node_params(args: argparse.Namespace, tmp: Path, *, params: PlatformParams, motion: GroundMotion | str,
                 deg: float, scale: float, duration: float | None, bag: Path) -> dict[str, dict[str, Any]]:
    import yaml

    preset = tmp / "platform.yaml"
    preset.write_text(yaml.safe_dump(platform_dict(params), sort_keys=False), encoding="utf-8")
    common = {"preset": str(preset), "direction": direction_text(getattr(args, "direction", None), deg)}
    if isinstance(motion, str):
        spec = absolute_spec(motion)
    else:  # a record built in code has no spec: write it (named after the record) for the node to read
        path = tmp / f"{re.sub(r'[^A-Za-z0-9_.-]+', '-', motion.name or 'motion')}.csv"
        write_csv(motion, path)
        spec = f"file:{path}"
    source = {**common, "rate": float(args.rate), "block_ms": float(args.block_ms), "motion": spec,
              "scale_percent": float(scale), "duration_s": float(duration or 0.0), "wait_for_subscribers": 2,
              "bag": str(args.replay or ""), "sample_rate_hz": float(args.sample_rate),
              **NOISE_LEVELS[args.noise]}
    return {"table_source": source, "twin": {**common, "from_test_info": True, "wait_for_subscribers": 1,
                                             "sample_rate_hz": float(args.sample_rate)},
            "ris_recorder": {"output": str(bag)}}


def _viewer_params(args: argparse.Namespace) -> dict[str, Any]:
    """The viewer node's parameters: the Rerun view and its file (markers always)."""
    save = str(Path(args.view_save).resolve()) if getattr(args, "view_save", None) else ""
    return {"view": str(getattr(args, "view", "") or ""), "save": save}


def _recorded_platform(bag: Path, runner: RunnerNode) -> PlatformParams | None:
    """The platform the twin used: the run's test_info as recorded in the bag (a replay: the recorded
    test's, not the command line's), else as the runner heard it. The bag first: the runner's latched
    test_info subscription was seen to miss a short rate-max replay's announcements (3 of 9 runs)
    while the twin and the recorder got them."""
    from ris_twin.io import open_bag

    docs: list[str] = []
    try:
        with open_bag(bag, strict=False) as reader:
            name = runner.contract.topic("test_info").name
            if name in reader.topics():
                docs = [str(msg.data) for _t, _ns, msg in reader.read([name])]
    except Exception:  # noqa: BLE001 - the summary must not fail the run
        docs = []
    heard = runner.infos.get(runner.run_id)
    for text in [*reversed(docs), *([json.dumps(heard)] if heard else [])]:
        try:
            doc = json.loads(text)
        except ValueError:
            continue
        info = parse_info(text) if isinstance(doc, dict) and doc.get("run_id") == runner.run_id else None
        if info is not None:
            return info[0]
    return None


def _forecast_summary(runner: RunnerNode, r: Any, echo: Any, *, on: bool) -> None:
    """The first impact_forecast warning and its lead on the twin's first impact (none: nothing said)."""
    warns = [(s, m) for k, lv, s, m in runner.raised if k == "impact_forecast" and lv > 0]
    if not warns:
        if on:
            echo("impact forecast: no warning" + (f" (and the twin predicted an impact at t = {r.impact_time_s:.3f} s: "
                                                  "a missed impact)" if r is not None and r.impact else ""))
        return
    t_w = float(warns[0][0] or "nan")
    if r is not None and r.impact:
        echo(f"impact forecast: first warning at t = {t_w:.3f} s, {r.impact_time_s - t_w:.2f} s before the twin's "
             f"first impact (t = {r.impact_time_s:.3f} s); {len(warns)} warning(s)")
    else:
        echo(f"impact forecast: first warning at t = {t_w:.3f} s; the twin predicted no impact (a false warning, "
             f"or the test stopped first); {len(warns)} warning(s)")


def _summary(runner: RunnerNode, params: PlatformParams, bag: Path, echo: Any, *, given: bool = False,
             forecast: bool = False) -> None:
    from ris_twin.io import open_bag

    params = params if given else (_recorded_platform(bag, runner) or params)
    cols, rows = runner.table()
    r = None
    if rows.shape[0]:
        ns = params.n_states
        i_acc = cols.index("ddu_x")
        r = response(params, rows[:, 0], rows[:, 1:1 + ns], rows[:, i_acc:i_acc + 3], np.zeros((rows.shape[0], 2)))
        cab = rows[:, i_acc + 3:].reshape(rows.shape[0], -1, 2)  # the twin's eq 5.6 total accelerations
        a_max_g = float(np.sqrt((cab**2).sum(axis=2)).max() / params.gravity)
        hit = f"yes, at t = {r.impact_time_s:.4f} s (bearing {r.impact_bearing}, {r.impact_bowl} bowl)" if r.impact \
            else "no"
        echo(f"summary: {rows.shape[0]} samples, t = {rows[0, 0]:.4f} .. {rows[-1, 0]:.4f} s; a_max = "
             f"{a_max_g:.4f} g, d_max = {r.d_max_m:.4f} m, theta_max = {r.theta_max_rad:.5f} rad, impact: {hit}")
    _forecast_summary(runner, r, echo, on=forecast)
    raised = sorted({(k, lv) for k, lv, _s, _m in runner.raised})
    echo("alarms raised: " + (", ".join(f"{k} (level {lv})" for k, lv in raised) or "none"))
    try:
        counts = open_bag(bag, strict=False).topics()
        echo(f"recorded {bag}: " + ", ".join(f"{k} {v.count}" for k, v in sorted(counts.items())))
    except Exception as exc:  # noqa: BLE001 - the summary must not fail the run
        echo(f"recorded bag {bag} not readable: {exc}")


def run_live(args: argparse.Namespace, *, params: PlatformParams, motion: GroundMotion | str, direction_deg: float,
             scale_percent: float, duration: float | None) -> int:
    """Run the twin live on ROS 2 and record it. Returns the exit code (0 = success).

    Raises:
        BagError: ``--replay`` names a bag that cannot be replayed (missing, not MCAP, cut short or
            damaged, or without the table motion); raised before any node or recorder starts.
    """
    if args.replay:  # a replay that cannot start fails here, leaving no empty bag behind
        from ris_twin.io import load_contract, open_bag

        with open_bag(args.replay) as reader:
            for _ in reader.read(raw=True):  # strict: a file cut short or damaged raises after the walk
                pass
            reader.require([load_contract().topic("table_motion").name])
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    name = args.name or _run_name(motion, scale_percent, direction_deg, args.replay)
    bag = out / f"{name}.mcap"
    with tempfile.TemporaryDirectory(prefix="ris_live_") as tmpd:
        tmp = Path(tmpd)
        nodes = _node_params(args, tmp, params=params, motion=motion, deg=direction_deg, scale=scale_percent,
                             duration=duration, bag=bag)
        run_id = new_id()  # the run's identity: test_info announces it, every block carries it
        nodes["table_source"].update(run_id=run_id, wait_for_twin=True)
        nodes["twin"].update(run_id=run_id, **_forecast_params(args))
        given = _platform_override(args)
        if given:
            nodes["twin"]["keep_platform"] = True
            _echo(f"live: the replay is twinned with the platform given by {', '.join(given)} (N = "
                  f"{params.n_cabinets}, e = ({params.ecc_x}, {params.ecc_y}) m), not the one the bag was recorded with")
        nodes["ris_recorder"].update(run_id=run_id)
        nodes["viewer"] = {**_viewer_params(args), "run_id": run_id}
        nodes["twin"]["wait_for_subscribers"] = 3  # the runner, the recorder, the viewer (at most 5 s; docs/twin.md)
        if nodes["viewer"]["view"] or nodes["viewer"]["save"]:  # the viewer streams the table too: wait for it as well
            nodes["table_source"]["wait_for_subscribers"] = 3
        udp = getattr(args, "source", "table") == "udp"
        if udp:
            _udp_nodes(args, nodes, run_id)
        status = _StatusLine(quiet=args.quiet)
        total = _run_length(args, motion, duration) if (args.replay or args.rate == 0) and not udp else None
        runner_fn = _run_single if args.single_process else _run_processes
        code, runner = runner_fn(nodes, tmp, status, run_id, (params, float(args.sample_rate), total))
        status.done()
        if runner is not None:
            _summary(runner, params, bag, _echo, given=bool(given), forecast=bool(getattr(args, "forecast", False)))
            runner.destroy_node()
        return code


def _udp_nodes(args: argparse.Namespace, nodes: dict[str, dict[str, Any]], run_id: str) -> None:
    """Replace table_source by udp_source (``--source udp``): the map's rate and block size, the DAQ's port.

    Raises:
        DaqError: the channel map is refused (naming the field). LiveError: --replay with --source udp.
    """
    from ris_twin.daq import load_channel_map
    from ris_twin.nodes._udp_config import live_udp_params

    if args.replay:
        raise LiveError("--replay", args.replay, "replays a bag with the table source: leave out --source udp")
    cmap = load_channel_map(args.udp_map or None)
    src = nodes.pop("table_source")
    block = max(1, round(float(args.block_ms) * 1e-3 * cmap.sample_rate_hz))
    nodes["udp_source"] = live_udp_params(args, preset=src["preset"], direction=src["direction"], block_size=block,
                                          run_id=run_id)
    nodes["twin"]["sample_rate_hz"] = cmap.sample_rate_hz


def _run_length(args: argparse.Namespace, motion: GroundMotion | str, duration: float | None) -> float | None:
    """The run's length in sample time (s), for the status line's progress and ETA; None if unknown."""
    try:
        if args.replay:
            from ris_twin.twin.recorded import scan_run

            scan = scan_run(args.replay)
            return scan.last["table_motion"] - scan.first["table_motion"]
        if duration:
            return float(duration)
        if isinstance(motion, str):
            from ris_twin.motion import load_motion

            motion = load_motion(motion)
        return float(motion.duration)
    except Exception:  # noqa: BLE001 - progress is a nicety: without it the status has no ETA
        return None


class _StatusLine:
    """The live status on stdout: rewritten in place (``\r``) on a terminal, a plain line every
    ``every_s`` otherwise; other lines (alarms, messages) first clear it."""

    PERIOD_S = 0.5

    def __init__(self, *, quiet: bool, every_s: float = 5.0) -> None:
        self.quiet, self.every_s = quiet, every_s
        self.tty = sys.stdout.isatty()
        self.shown = False
        self.last = -math.inf

    def echo(self, text: str) -> None:
        if self.quiet:
            return
        if self.shown:
            sys.stdout.write("\r\x1b[K")
            self.shown = False
        _echo(text)

    def show(self, line: str) -> None:
        if self.quiet or not line:
            return
        if self.tty:
            sys.stdout.write("\r" + line + "\x1b[K")
            sys.stdout.flush()
            self.shown = True
        elif time.monotonic() - self.last >= self.every_s:
            self.last = time.monotonic()
            _echo(f"live: {line}")

    def done(self) -> None:
        if self.shown:
            sys.stdout.write("\n")
            sys.stdout.flush()
            self.shown = False


class _Stop:
    def __init__(self) -> None:
        self.flag = threading.Event()
        self._old = {s: signal.signal(s, self._handle) for s in (signal.SIGINT, signal.SIGTERM)}

    def _handle(self, signum: int, _frame: Any) -> None:
        self.flag.set()

    def restore(self) -> None:
        for s, h in self._old.items():
            signal.signal(s, h)


def _init_free_domain(env: dict[str, str], echo: Any, run_id: str) -> tuple[Context, RunnerNode, SingleThreadedExecutor]:
    """A runner node on a domain where no other run is live: the user's ROS_DOMAIN_ID (refused when
    busy) or, when none was set, a free one of 215-232 (said which): with 7400 + 250 d as the base
    port those domains stay clear of Linux's ephemeral ports (32768-60999), as do 0-101.

    Raises:
        LiveError: the user's domain has another live run on it (names it), or no free domain found.
    """
    import random

    chosen = "ROS_DOMAIN_ID" in os.environ
    domain = int(env["ROS_DOMAIN_ID"])
    tried: list[int] = []
    for _attempt in range(6):
        ctx = Context()
        rclpy.init(context=ctx, domain_id=domain, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        runner = RunnerNode(echo, run_id, context=ctx)
        exe = SingleThreadedExecutor(context=ctx)
        exe.add_node(runner)
        other = probe_domain(runner, exe)
        if other is None:
            if tried:
                echo(f"live: domain{'s' if len(tried) > 1 else ''} {', '.join(map(str, tried))} busy with another "
                     f"run; this run uses ROS_DOMAIN_ID={domain}")
            env["ROS_DOMAIN_ID"] = os.environ["ROS_DOMAIN_ID"] = str(domain)
            return ctx, runner, exe
        exe.shutdown()
        runner.destroy_node()
        rclpy.try_shutdown(context=ctx)
        if chosen:
            raise LiveError("ROS_DOMAIN_ID", domain, f"another run is live on this domain ({other}); stop it, or "
                            "choose a free domain (unset ROS_DOMAIN_ID and ris-twin live picks one)")
        tried.append(domain)
        domain = random.SystemRandom().randint(215, 232)  # noqa: S311 - ports clear of Linux's ephemeral range
    raise LiveError("ROS_DOMAIN_ID", tried, "every domain tried has another live run")


def _start_view(nodes: dict[str, dict[str, Any]], echo: Any) -> Any:
    """``--view spawn|web``: start the Rerun viewer here (so its address is printed) and give the viewer
    node its URL; the process (None for a URL or no view). A web viewer ends with this process."""
    mode = nodes["viewer"]["view"]
    if mode not in ("spawn", "web"):
        return None
    from ris_twin.nodes._procs import _death_signal_hook
    from ris_twin.viz.live_stream import start_viewer
    from ris_twin.viz.rerun_scene import rerun_binary

    proc, url, say = start_viewer(mode, rerun_bin=rerun_binary(), preexec=_death_signal_hook(os.getpid()))
    nodes["viewer"]["view"] = url
    echo(say + ("" if mode == "spawn" else " (it stops with ris-twin live; --view-save keeps the stream)"))
    return proc


def _stop_view(proc: Any) -> None:
    if proc is not None and "--serve-web" in proc.args and proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(5.0)
        except Exception:  # noqa: BLE001 - it is killed then
            proc.kill()


VIEW_END_WAIT_S = 20.0
"""At the end of a run with a Rerun view or file, the viewer is given this long (wall) to show the twin's
last rows and write its closing line: a viewer starved of CPU (nice +10 on a loaded machine) was seen
to be seconds behind the twin."""


def _wait_for_view(viewer: Child | None, params: dict[str, Any], stop: Any, exe: Any) -> None:
    if viewer is None or not (params.get("view") or params.get("save")):
        return
    deadline = time.monotonic() + VIEW_END_WAIT_S
    while not stop.flag.is_set() and time.monotonic() < deadline and viewer.poll() is None \
            and "live view: " not in viewer.tail(40):
        exe.spin_once(timeout_sec=0.1)


def _viewer_figures(viewer: Child, echo: Any) -> None:
    """Echo the viewer's last ``live view:`` line (what it showed and dropped), if it wrote one."""
    lines = [ln for ln in viewer.tail(40).splitlines() if "live view: " in ln and "frames" in ln]
    if lines:
        echo(lines[-1][lines[-1].index("live view: "):])


def _run_processes(nodes: dict[str, dict[str, Any]], tmp: Path, out: _StatusLine, run_id: str,
                   run: tuple[PlatformParams, float, float | None]) -> tuple[int, RunnerNode | None]:
    echo = out.echo
    env = live_env()
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ[PROFILE_ENV] = env[PROFILE_ENV]  # this process' own participant on loopback too
    ctx, runner, exe = _init_free_domain(env, echo, run_id)
    runner.total_s = run[2]
    runner.start_status(_StatusLine.PERIOD_S, out.show, run[0], run[1])
    stop = _Stop()
    mod = {"table_source": "table_source", "udp_source": "udp_source", "twin": "twin", "ris_recorder": "recorder",
           "viewer": "viewer"}
    src = "udp_source" if "udp_source" in nodes else "table_source"
    src_name = "UDP source" if src == "udp_source" else "table source"
    kids: dict[str, Child] = {}
    code, status, reason = 0, "completed", f"the {src_name} finished and the twin processed every sample"
    view_proc = None
    try:
        view_proc = _start_view(nodes, echo)
        files = {k: write_params(tmp / f"{k}.yaml", k, v) for k, v in nodes.items()}
        for key in ("viewer", "ris_recorder", "twin"):  # the viewer first: it imports the most
            kids[key] = Child(mod[key], files[key], tmp / f"{key}.log", env)
        tm, tb = runner.contract.topic("table_motion").name, runner.contract.topic("twin_block").name
        streams = int(bool(nodes["viewer"].get("view") or nodes["viewer"].get("save")) and kids["viewer"].poll() is None)
        deadline = time.monotonic() + 30.0
        while not stop.flag.is_set() and time.monotonic() < deadline and not (
                runner.count_subscribers(tm) >= 2 + streams and  # noqa: PLR2004
                runner.count_subscribers(tb) >= 2 + (kids["viewer"].poll() is None)):  # noqa: PLR2004
            exe.spin_once(timeout_sec=0.05)
        kids[src] = Child(src, files[src], tmp / f"{src}.log", env)
        echo(f"live: run {run_id[:8]} on domain {env['ROS_DOMAIN_ID']}, recording to {nodes['ris_recorder']['output']}")
        if src == "udp_source":
            u = nodes[src]
            # said once its socket is bound (its test_info says so): datagrams sent before go to a closed port
            # (a test that sent at this line lost the first 0.05-0.44 s while the source was still importing)
            bound_by = time.monotonic() + 30.0
            while not stop.flag.is_set() and time.monotonic() < bound_by and kids[src].poll() is None and \
                    (runner.infos.get(run_id) or {}).get("source") != "udp":
                exe.spin_once(timeout_sec=0.05)
            echo(f"live: waiting for the DAQ's datagrams on udp://{u['bind']}:{u['port']} (map "
                 f"{u['map'] or 'thesis_11ch'}); a stand-in: ris-twin daq-send --port {u['port']}")
        src_code: int | None = None
        end_wait: float | None = None
        dead: str | None = None
        viewer_down = False
        while not stop.flag.is_set():
            exe.spin_once(timeout_sec=0.05)
            if not viewer_down and kids["viewer"].poll() is not None:  # the run goes on without its view
                viewer_down = True
                echo(f"live: {kids['viewer'].describe()}; the run goes on without it; its log:\n{kids['viewer'].tail()}")
            src_code = kids[src].poll() if src_code is None else src_code
            if src_code is not None and end_wait is None:
                end_wait = time.monotonic() + (30.0 if src_code == 0 else 1.0)
            if end_wait is not None and (runner.ended or time.monotonic() > end_wait):
                break
            dead = next((n for n, k in kids.items() if n not in (src, "viewer") and k.poll() is not None),
                        None)
            if dead is not None:
                break
        t_end = time.monotonic() + 0.5
        while time.monotonic() < t_end:
            exe.spin_once(timeout_sec=0.05)
        _wait_for_view(kids.get("viewer"), nodes.get("viewer", {}), stop, exe)
        if stop.flag.is_set():
            echo("live: interrupted, stopping the nodes")
            code, status, reason = 130, "interrupted", "ris-twin live stopped by a signal (Ctrl-C or SIGTERM)"
        elif dead is not None:
            how = kids[dead].describe()
            echo(f"live: {how} during the run; its log:\n{kids[dead].tail()}")
            code, status, reason = 1, "failed", f"{how} during the run"
        elif src_code:
            how = kids[src].describe()
            echo(f"live: the {src_name} failed ({how}):\n{kids[src].tail()}")
            code, status, reason = 1, "failed", f"the {src_name} failed ({how})"
        elif not runner.ended:
            echo("live: the twin did not finish the run within 30 s of the input's end; its log:\n" + kids["twin"].tail())
            code, status, reason = 1, "failed", "the twin did not finish the run within 30 s of the input's end"
    except Exception as exc:  # noqa: BLE001 - reported in one line, never a traceback
        echo(f"live: {exc}")
        code, status, reason = 1, "failed", str(exc)
    finally:
        runner.publish_status(status, reason)
        t_end = time.monotonic() + 0.3
        while time.monotonic() < t_end:
            exe.spin_once(timeout_sec=0.05)
        for key in (src, "twin", "ris_recorder", "viewer"):
            if key in kids:
                kids[key].stop()
        _stop_view(view_proc)
        if "viewer" in kids:
            _viewer_figures(kids["viewer"], echo)
        stop.restore()
        exe.shutdown()
        rclpy.try_shutdown(context=ctx)
    return code, runner


def _run_single(nodes: dict[str, dict[str, Any]], tmp: Path, out: _StatusLine, run_id: str,
                run: tuple[PlatformParams, float, float | None]) -> tuple[int, RunnerNode | None]:
    from ris_twin.nodes.recorder import Recorder
    from ris_twin.nodes.table_source import TableSource
    from ris_twin.nodes.twin import TwinNode
    from ris_twin.nodes.viewer import ViewerNode

    echo = out.echo

    env = live_env()
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ[PROFILE_ENV] = env[PROFILE_ENV]  # this process' own participant on loopback too
    ctx, runner, probe_exe = _init_free_domain(env, echo, run_id)
    probe_exe.shutdown()
    runner.destroy_node()
    rclpy.try_shutdown(context=ctx)
    view_proc = _start_view(nodes, echo)
    files = [str(write_params(tmp / f"{k}.yaml", k, v)) for k, v in nodes.items()]
    argv = ["--ros-args", *[x for f in files for x in ("--params-file", f)]]
    rclpy.init(args=argv, domain_id=int(env["ROS_DOMAIN_ID"]))
    exe = MultiThreadedExecutor(num_threads=4)
    made: list[Any] = []
    code, status, reason = 0, "completed", "the table source finished and the twin processed every sample"
    try:
        runner = RunnerNode(echo, run_id)
        runner.total_s = run[2]
        runner.start_status(_StatusLine.PERIOD_S, out.show, run[0], run[1])
        recorder, twin, viewer = Recorder(), TwinNode(), ViewerNode()
        made += [runner, recorder, twin, viewer]
        for n in made:
            exe.add_node(n)
        if "udp_source" in nodes:
            from ris_twin.nodes.udp_source import UdpSource

            source: Any = UdpSource()
        else:
            source = TableSource()
        made.append(source)
        exe.add_node(source)
        echo(f"live (single process): run {run_id[:8]} on domain {env['ROS_DOMAIN_ID']}")
        exe.spin_until_future_complete(source.done)
        end = time.monotonic() + 30.0
        while not runner.ended and time.monotonic() < end:
            exe.spin_once(timeout_sec=0.05)
        if not runner.ended:
            code, status, reason = 1, "failed", "the twin did not finish the run within 30 s of the input's end"
    except KeyboardInterrupt:
        code, status, reason = 130, "interrupted", "ris-twin live stopped by Ctrl-C"
    except Exception as exc:  # noqa: BLE001 - reported, never a traceback
        echo(f"live: {exc}")
        code, status, reason = 1, "failed", str(exc)
    finally:
        if made:
            made[0].publish_status(status, reason)
            for _ in range(6):
                exe.spin_once(timeout_sec=0.05)
        for n in reversed(made):
            if hasattr(n, "close"):
                n.close()
            if n is not made[0]:
                n.destroy_node()
        exe.shutdown()
        rclpy.try_shutdown()
        _stop_view(view_proc)
    return code, (made[0] if made else None)
