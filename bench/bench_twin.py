"""Throughput of the twin engine (samples/s) at the 4096-Hz DAQ rate, N = 1 and N = 8.

Feeds a synthetic side-to-side test (model truth + noise-free string pots and platform
accelerometers) through ``TwinEngine.process`` in blocks of several sizes, with and without the
sensor streams (the measured pose is the exact string-pot inverse), and prints samples/s and the
real-time margin (throughput / 4096 Hz). Run: ``.venv/bin/python bench/bench_twin.py``.
"""
from __future__ import annotations

import sys
import time

from ris_twin.model import load_preset
from ris_twin.motion import verteq2
from ris_twin.twin import InputBlock, SyntheticTest, TwinEngine, synthetic_test

RATE = 4096.0


def measure(test: SyntheticTest, block_size: int, *, sensors: bool, seconds: float = 8.0) -> float:
    """Samples per wall second over the first ``seconds`` of the test (best of 2)."""
    blocks = list(test.blocks(block_size))[: max(1, int(seconds * RATE) // block_size)]
    if not sensors:
        blocks = [InputBlock(b.t, b.d, b.a) for b in blocks]
    n = sum(len(b) for b in blocks)
    best = float("inf")
    for _ in range(2):
        eng = TwinEngine(test.twin_config())
        start = time.perf_counter()
        for b in blocks:
            eng.process(b)
        best = min(best, time.perf_counter() - start)
    return n / best


def main(seconds: float = 8.0) -> int:
    motion = verteq2()
    print(f"twin engine throughput, {motion.name} side-to-side at {RATE:.0f} Hz, {seconds:g} s of record")
    print(f"{'preset':8} {'block':>6} {'sensors':>8} {'samples/s':>12} {'x real time':>12}")
    for preset in ("single", "ganged8"):
        test = synthetic_test(load_preset(preset), motion, 90.0, rate_hz=RATE, duration=seconds + 1.0)
        for size in (64, 256, 4096):
            for sensors in (False, True):
                rate = measure(test, size, sensors=sensors, seconds=seconds)
                print(f"{preset:8} {size:6d} {'yes' if sensors else 'no':>8} {rate:12,.0f} {rate / RATE:12.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
