"""Sustained recorder throughput: messages/s into MCAP with nothing lost.

Starts the recorder node (subprocess) on 4 block topics and 4 publisher processes (one per topic,
k = 1 sample blocks, paced at RATE msg/s each for SECONDS), stops the recorder with SIGINT and
counts what reached the bag. Prints published, recorded, lost and the recorded rate.
Run: ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST .venv/bin/python bench/bench_recorder.py [RATE] [SECONDS]
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

KEYS = ("table_motion", "string_pots", "platform_accel", "twin_block")
PUB = r"""
import sys, time, numpy as np, rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray
from ris_twin.io import fill_float64_multiarray, load_contract
key, rate, secs = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
spec = load_contract().topic(key); cols = spec.columns or ("t", "u_x")
rclpy.init(); node = rclpy.create_node("bench_pub_" + key)
pub = node.create_publisher(Float64MultiArray, spec.name, QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE))
while pub.get_subscription_count() == 0: time.sleep(0.05)
time.sleep(1.0); m = Float64MultiArray(); a = np.zeros((1, len(cols))); n = int(rate * secs); t0 = time.monotonic()
for i in range(n):
    a[0, 0] = i; fill_float64_multiarray(m, cols, a); pub.publish(m)
    if i % 100 == 99:
        d = t0 + (i + 1) / rate - time.monotonic()
        if d > 0: time.sleep(d)
print(n, time.monotonic() - t0, flush=True); time.sleep(2.0); node.destroy_node(); rclpy.try_shutdown()
"""


def main() -> None:
    rate = float(sys.argv[1]) if len(sys.argv) > 1 else 6000.0
    secs = float(sys.argv[2]) if len(sys.argv) > 2 else 5.0
    env = dict(os.environ, ROS_DOMAIN_ID=str(150 + os.getpid() % 50), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    bag = Path(tempfile.mkdtemp()) / "bench"
    rec = subprocess.Popen([sys.executable, "-m", "ris_twin.nodes.recorder", "--ros-args", "-p", f"output:={bag}",
                            "-p", f"topics:=[{','.join(KEYS)}]", "-p", "queue_depth:=5000"],
                           env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    pubs = [subprocess.Popen([sys.executable, "-c", PUB, k, str(rate), str(secs)], env=env, stdout=subprocess.PIPE, text=True) for k in KEYS]
    sent = 0
    for p in pubs:
        out, _ = p.communicate(timeout=secs + 60)
        sent += int(out.split()[0])
    time.sleep(1.0)
    rec.send_signal(signal.SIGINT)
    rec.communicate(timeout=30)
    from ris_twin.io import open_bag  # noqa: PLC0415

    times = []
    with open_bag(bag) as r:
        for _t, log_ns, _d in r.read(raw=True):
            times.append(log_ns)
    got = len(times)
    span = (max(times) - min(times)) / 1e9 if times else float("nan")
    print(f"publishers: {len(KEYS)} x {rate:.0f} msg/s for {secs:.1f} s (k=1 blocks, ~100 B each)")
    print(f"published {sent}, recorded {got}, lost {sent - got}")
    print(f"recorded rate: {got / span:.0f} msg/s over {span:.2f} s of log time")


if __name__ == "__main__":
    main()
