"""Helper process for test_recover: write steadily (1000 blocks/s + 10 Hz strings) until killed."""
import sys
import time

import numpy as np

from ris_twin.io import BagWriter, load_contract

c = load_contract()
cols = c.topic("table_motion").columns
with BagWriter(sys.argv[1], c, flush_interval_s=0.5) as w:
    i = 0
    t0 = time.monotonic()
    print("started", flush=True)
    while True:
        now = time.time_ns()
        w.write_block("table_motion", cols, np.full((4, 5), float(i)), now)
        if i % 100 == 0:
            w.write("test_info", {"data": str(i)}, now)
        i += 1
        delay = t0 + i / 1000.0 - time.monotonic()
        if delay > 0:
            time.sleep(delay)
