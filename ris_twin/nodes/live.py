"""``ris-twin live``: table source, twin, recorder and viewer on ROS 2, as four processes or in one.

The CLI parses the model and motion options and calls :func:`run_live`; this module adds the live
options (:func:`add_live_arguments`), starts the nodes, prints alarms as they are raised and a
summary at the end, and leaves ``OUT/<run>.mcap`` with the inputs and every twin output.
"""
from __future__ import annotations

import argparse
import os
import re
import signal
import tempfile
import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import rclpy
from rclpy.context import Context
from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor

from ris_twin.io.dds import PROFILE_ENV
from ris_twin.motion.synthetic import write_csv
from ris_twin.nodes._live_args import NOISE_LEVELS, LiveError, add_live_arguments, forecast_params, platform_override
from ris_twin.nodes._live_report import StatusLine, echo, summary
from ris_twin.nodes._live_view import start_view, stop_view, viewer_figures, wait_for_view
from ris_twin.nodes._procs import Child, live_env, write_params
from ris_twin.nodes._record import absolute_spec, direction_text, spec_base
from ris_twin.nodes._runner import RunnerNode, probe_domain
from ris_twin.twin.run_identity import new_id
from ris_twin.twin.test_info import platform_dict

if TYPE_CHECKING:
    from ris_twin.model import PlatformParams
    from ris_twin.motion import GroundMotion

__all__ = ["LiveError", "add_live_arguments", "run_live"]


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
        nodes["twin"].update(run_id=run_id, **forecast_params(args))
        given = platform_override(args)
        if given:
            nodes["twin"]["keep_platform"] = True
            echo(f"live: the replay is twinned with the platform given by {', '.join(given)} (N = "
                  f"{params.n_cabinets}, e = ({params.ecc_x}, {params.ecc_y}) m), not the one the bag was recorded with")
        nodes["ris_recorder"].update(run_id=run_id)
        nodes["viewer"] = {**_viewer_params(args), "run_id": run_id}
        nodes["twin"]["wait_for_subscribers"] = 3  # the runner, the recorder, the viewer (at most 5 s; docs/twin.md)
        if nodes["viewer"]["view"] or nodes["viewer"]["save"]:  # the viewer streams the table too: wait for it as well
            nodes["table_source"]["wait_for_subscribers"] = 3
        udp = getattr(args, "source", "table") == "udp"
        if udp:
            _udp_nodes(args, nodes, run_id)
        status = StatusLine(quiet=args.quiet)
        total = _run_length(args, motion, duration) if (args.replay or args.rate == 0) and not udp else None
        runner_fn = _run_single if args.single_process else _run_processes
        code, runner = runner_fn(nodes, tmp, status, run_id, (params, float(args.sample_rate), total))
        status.done()
        if runner is not None:
            summary(runner, params, bag, echo, given=bool(given), forecast=bool(getattr(args, "forecast", False)))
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


def _run_processes(nodes: dict[str, dict[str, Any]], tmp: Path, out: StatusLine, run_id: str,
                   run: tuple[PlatformParams, float, float | None]) -> tuple[int, RunnerNode | None]:
    echo = out.echo
    env = live_env()
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ[PROFILE_ENV] = env[PROFILE_ENV]  # this process' own participant on loopback too
    ctx, runner, exe = _init_free_domain(env, echo, run_id)
    runner.total_s = run[2]
    runner.start_status(StatusLine.PERIOD_S, out.show, run[0], run[1])
    stop = _Stop()
    mod = {"table_source": "table_source", "udp_source": "udp_source", "twin": "twin", "ris_recorder": "recorder",
           "viewer": "viewer"}
    src = "udp_source" if "udp_source" in nodes else "table_source"
    src_name = "UDP source" if src == "udp_source" else "table source"
    kids: dict[str, Child] = {}
    code, status, reason = 0, "completed", f"the {src_name} finished and the twin processed every sample"
    view_proc = None
    try:
        view_proc = start_view(nodes, echo)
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
        wait_for_view(kids.get("viewer"), nodes.get("viewer", {}), stop, exe)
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
        stop_view(view_proc)
        if "viewer" in kids:
            viewer_figures(kids["viewer"], echo)
        stop.restore()
        exe.shutdown()
        rclpy.try_shutdown(context=ctx)
    return code, runner


def _run_single(nodes: dict[str, dict[str, Any]], tmp: Path, out: StatusLine, run_id: str,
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
    view_proc = start_view(nodes, echo)
    files = [str(write_params(tmp / f"{k}.yaml", k, v)) for k, v in nodes.items()]
    argv = ["--ros-args", *[x for f in files for x in ("--params-file", f)]]
    rclpy.init(args=argv, domain_id=int(env["ROS_DOMAIN_ID"]))
    exe = MultiThreadedExecutor(num_threads=4)
    made: list[Any] = []
    code, status, reason = 0, "completed", "the table source finished and the twin processed every sample"
    try:
        runner = RunnerNode(echo, run_id)
        runner.total_s = run[2]
        runner.start_status(StatusLine.PERIOD_S, out.show, run[0], run[1])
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
        stop_view(view_proc)
    return code, (made[0] if made else None)
