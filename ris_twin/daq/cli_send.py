"""``ris-twin daq-send``: stand in for the lab's Simulink model and send a test as UDP datagrams.

Plays a simulated test (the ``ris-twin simulate`` / ``live`` options: --motion, --scale, --direction,
--preset ...) or the input streams of a bag (--bag) through the channel map's inverse (SI -> volts)
as datagrams of k samples x C channels to 127.0.0.1:PORT, in real time x --rate or as fast as
possible, with optional injected loss, reordering and duplication::

    ris-twin daq-send --port 25000 --motion verteq2 --scale 50 --direction side-to-side
    ris-twin daq-send --port 25000 --bag bags/pulse15_front-to-back.mcap --samples-per-datagram 64 --rate max
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from ris_twin.daq.channel_map import (
    BYTE_ORDERS,
    COUNTER_UNITS,
    COUNTERS,
    DTYPES,
    load_channel_map,
)
from ris_twin.daq.errors import DaqError
from ris_twin.daq.sender import Faults, Pacer, datagrams

if TYPE_CHECKING:
    from numpy.typing import NDArray

    from ris_twin.daq.channel_map import ChannelMap

__all__ = ["SentTest", "add_daq_send_arguments", "bag_streams", "raw_test", "run_daq_send_cli", "simulated_streams"]


def _probability(option: str):  # type: ignore[no-untyped-def]
    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            v = math.nan
        if not 0.0 <= v <= 1.0:
            raise argparse.ArgumentTypeError(f"{option} {text}: must be a probability in [0, 1]")
        return v
    return parse


def _rate(text: str) -> float:
    if text.strip().lower() == "max":
        return 0.0
    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if not 0.0 < v <= 1000.0:
        raise argparse.ArgumentTypeError(f"--rate {text}: must be a speed factor in (0, 1000] or 'max'")
    return v


def _int_in(option: str, lo: int, hi: int):  # type: ignore[no-untyped-def]
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            v = lo - 1
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"{option} {text}: must be an integer in [{lo}, {hi}]")
        return v
    return parse


def add_daq_send_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``ris-twin daq-send``."""
    from ris_twin.cli import add_model_arguments

    add_model_arguments(p)
    g = p.add_argument_group("DAQ stream (defaults: the channel map's datagram section)")
    g.add_argument("--bag", metavar="BAG.mcap", help="send the input streams of this bag instead of simulating")
    g.add_argument("--map", metavar="MAP.yaml", help="channel map (default msg_config/daq/thesis_11ch.yaml)")
    g.add_argument("--host", default="127.0.0.1", help="destination address (default 127.0.0.1)")
    g.add_argument("--port", type=_int_in("--port", 1, 65535), default=25000, help="destination port (default 25000)")
    g.add_argument("--samples-per-datagram", type=_int_in("--samples-per-datagram", 1, 4096), default=1, metavar="K",
                   help="samples (frames) per datagram in [1, 4096] (default 1: a Simulink model stepping at the rate)")
    g.add_argument("--dtype", choices=DTYPES, help="channel value type")
    g.add_argument("--byte-order", choices=BYTE_ORDERS, help="byte order")
    g.add_argument("--counter", choices=COUNTERS, help="leading sample counter")
    g.add_argument("--counter-unit", choices=COUNTER_UNITS, help="what the counter counts")
    g.add_argument("--start-index", type=_int_in("--start-index", 0, 2**53), default=None,
                   help="the first sample's counter (default: the first stamp x rate)")
    g.add_argument("--rate", type=_rate, default=1.0, metavar="FACTOR|max", help="speed: 1 = real time (default)")
    g.add_argument("--drop", type=_probability("--drop"), default=0.0, metavar="P", help="drop a datagram with P")
    g.add_argument("--reorder", type=_probability("--reorder"), default=0.0, metavar="P",
                   help="hold a datagram back behind the next 1-2 with P")
    g.add_argument("--duplicate", type=_probability("--duplicate"), default=0.0, metavar="P",
                   help="send a datagram twice with P")
    g.add_argument("--seed", type=_int_in("--seed", 0, 2**31 - 1), default=0, help="seed of faults and noise")
    g.add_argument("--noise-v", type=float, default=0.0, metavar="V", help="white sensor noise in raw volts (std)")
    g.add_argument("--quiet", action="store_true", help="no summary line")


@dataclass(frozen=True, slots=True)
class SentTest:
    """The samples a sender plays: stamps (n,), raw frames (n, C), the first sample's index."""

    t: NDArray[np.float64]
    raw: NDArray[np.float64]
    first_index: int
    label: str


def simulated_streams(args: argparse.Namespace, rate_hz: float) -> tuple[dict[str, NDArray[np.float64]], float, str]:
    """The simulated test of the model options: (streams t, d, a, string_pots, platform_accel; direction; label)."""
    from ris_twin.cli import motion_from_args, params_from_args
    from ris_twin.twin import default_layout, synthetic_test

    params = params_from_args(args)
    motion, deg = motion_from_args(args)
    motion = motion.scaled(args.scale)
    test = synthetic_test(params, motion, deg, rate_hz=rate_hz, layout=default_layout(params, deg),
                          duration=args.duration)
    streams = {"t": test.t, "d": test.d, "a": test.a, "string_pots": test.string_pots,
               "platform_accel": test.platform_accel}
    return streams, deg, f"{motion.name or args.motion} at {args.scale:g} %, {deg:g} deg"


def bag_streams(path: str, rate_hz: float) -> tuple[dict[str, NDArray[np.float64]], float, str]:
    """The input streams of a bag (sensor rows matched to the table rows by stamp).

    Raises:
        DaqError: the bag's rate differs from the map's.
    """
    from ris_twin.twin.recorded import load_run

    run = load_run(path, purpose="ris-twin daq-send")
    if abs(run.rate_hz - rate_hz) > 1e-6 * rate_hz:
        raise DaqError("--bag", path, f"is sampled at {run.rate_hz:g} Hz, the channel map's sample_rate_hz is "
                       f"{rate_hz:g} Hz: use a map of that rate")
    tm = run.table
    t = tm.col("t")
    out = {"t": t, "d": np.column_stack([tm.col("d_x"), tm.col("d_y")]),
           "a": np.column_stack([tm.col("a_x"), tm.col("a_y")])}
    for key in ("string_pots", "platform_accel"):
        b = run.blocks.get(key)
        if b is not None:
            pos = np.searchsorted(b.col("t"), t)
            ok = (pos < len(b)) & (b.col("t")[np.minimum(pos, len(b) - 1)] == t)
            vals = np.full((t.shape[0], b.data.shape[1] - 1), np.nan)
            vals[ok] = b.data[pos[ok], 1:]
            out[key] = vals
    return out, run.direction_deg, f"bag {path}"


def raw_test(cmap: ChannelMap, streams: dict[str, NDArray[np.float64]], direction_deg: float, *, noise_v: float = 0.0,
             seed: int = 0, start_index: int | None = None, label: str = "") -> SentTest:
    """A test's SI streams -> the raw frames the DAQ would send (the map's inverse chain)."""
    t = streams["t"]
    raw = cmap.to_raw(t, streams["d"], streams["a"], streams.get("string_pots"), streams.get("platform_accel"),
                      direction_deg=direction_deg, rng=np.random.default_rng(seed), noise_v=noise_v)
    first = round(float(t[0]) * cmap.sample_rate_hz) if start_index is None else start_index
    return SentTest(t, raw, int(first), label)


def run_daq_send_cli(args: argparse.Namespace) -> int:
    """Send the test; 0 when every datagram was sent."""
    cmap = load_channel_map(args.map)
    fmt = cmap.datagram
    fmt = replace(fmt, **{k: v for k, v in (("dtype", args.dtype), ("byte_order", args.byte_order),
                                             ("counter", args.counter), ("counter_unit", args.counter_unit))
                          if v is not None})
    if args.noise_v < 0 or not math.isfinite(args.noise_v) or args.noise_v > 10:
        raise DaqError("--noise-v", args.noise_v, "must be a noise std in [0, 10] V")
    rate = cmap.sample_rate_hz
    streams, deg, label = bag_streams(args.bag, rate) if args.bag else simulated_streams(args, rate)
    test = raw_test(cmap, streams, deg, noise_v=args.noise_v, seed=args.seed, start_index=args.start_index,
                    label=label)
    faults = Faults(drop=args.drop, duplicate=args.duplicate, reorder=args.reorder, seed=args.seed)
    k = args.samples_per_datagram
    pacer = Pacer(args.host, args.port, rate, args.rate)
    if not args.quiet:
        print(f"daq-send: {label}: {test.raw.shape[0]} samples x {cmap.n_channels} channels at {rate:g} Hz "
              f"({test.raw.shape[0] / rate:.2f} s) to {args.host}:{args.port}, {k} per datagram, {fmt.dtype} "
              f"{fmt.byte_order}-endian, counter {fmt.counter}, rate {args.rate or 'max'}", flush=True)
    t0 = time.monotonic()
    try:
        pacer.send(faults.apply(datagrams(fmt, test.raw, k, first_index=test.first_index)))
    except KeyboardInterrupt:
        print(f"daq-send: interrupted after {pacer.sent} datagrams", file=sys.stderr)
        return 130
    finally:
        pacer.close()
    log = faults.log
    if not args.quiet:
        print(f"daq-send: sent {pacer.sent} datagrams ({pacer.bytes} bytes) in {time.monotonic() - t0:.2f} s; "
              f"injected: {len(log.dropped)} dropped ({log.dropped_samples} samples), {len(log.duplicated)} "
              f"duplicated, {len(log.reordered)} reordered", flush=True)
    return 0
