"""The options of ``ris-twin live`` beyond the model and motion ones, and their parsers (one line each
for a wrong value, naming the option and its range)."""
from __future__ import annotations

import argparse
import math
from typing import Any

from ris_twin import limits
from ris_twin.errors import RisTwinError

__all__ = ["NOISE_LEVELS", "LiveError", "add_live_arguments", "forecast_params", "platform_override"]


class LiveError(RisTwinError):
    """ris-twin live cannot run (a busy domain, ...)."""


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


def platform_override(args: argparse.Namespace) -> list[str]:
    """A replay's platform options given explicitly (they override the bag's recorded platform)."""
    from ris_twin.cli import platform_options

    return platform_options(args) if getattr(args, "replay", None) else []


def forecast_params(args: argparse.Namespace) -> dict[str, Any]:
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
    from ris_twin.viz.viewer_process import parse_view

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
