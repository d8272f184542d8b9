"""recorder: record contract topics into an MCAP bag (rosbag2 layout) straight from the wire.

Raw subscriptions hand over the serialized CDR bytes, which go into the bag unchanged (no
deserialisation), so the node keeps up with tens of thousands of messages per second.
Parameters: ``output`` (bag directory, or a path ending in .mcap), ``topics`` (contract keys or
names; empty = all), ``split_size_mb`` and ``split_duration_s`` (0 = no split), ``queue_depth``.
"""
from __future__ import annotations

import importlib
import time
from dataclasses import dataclass
from functools import partial

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ris_twin.io import BagWriter, TopicSpec, load_contract

__all__ = ["Recorder", "RecorderConfig", "main"]


@dataclass(frozen=True, slots=True)
class RecorderConfig:
    """The recorder's parameters, validated once."""

    output: str
    topics: tuple[str, ...] = ()
    split_size_mb: float = 0.0
    split_duration_s: float = 0.0
    queue_depth: int = 1000

    def __post_init__(self) -> None:
        if not self.output:
            raise ValueError("RecorderConfig.output = '': must name a bag directory or .mcap file")
        if self.split_size_mb < 0 or self.split_duration_s < 0 or self.queue_depth < 1:
            raise ValueError(f"{self}: split sizes must be >= 0 and queue_depth >= 1")


def _message_class(type_name: str) -> type:
    pkg, _, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.msg"), name)


def _qos(spec: TopicSpec, depth: int) -> QoSProfile:
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=max(spec.qos.depth, depth),
        reliability=ReliabilityPolicy.RELIABLE if spec.qos.reliability == "reliable" else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if spec.qos.durability == "transient_local" else DurabilityPolicy.VOLATILE,
    )


class Recorder(Node):
    """Subscribe (raw) to the chosen contract topics and write every message to one bag."""

    def __init__(self) -> None:
        super().__init__("ris_recorder")
        self.config = RecorderConfig(
            output=self.declare_parameter("output", f"ris_bag_{time.strftime('%Y%m%d_%H%M%S')}").value,
            topics=tuple(self.declare_parameter("topics", [""]).value or ()),
            split_size_mb=float(self.declare_parameter("split_size_mb", 0.0).value),
            split_duration_s=float(self.declare_parameter("split_duration_s", 0.0).value),
            queue_depth=int(self.declare_parameter("queue_depth", 1000).value),
        )
        contract = load_contract()
        self.specs = contract.select([t for t in self.config.topics if t])
        cfg = self.config
        self.writer = BagWriter(
            cfg.output,
            contract,
            split_size_bytes=int(cfg.split_size_mb * 1e6) or None,
            split_duration_s=cfg.split_duration_s or None,
        )
        self._subs: dict[str, object] = {}
        for spec in self.specs:
            self.writer.add_topic(spec.name, spec.type, spec.qos)
            cb = partial(self._on_message, spec.name)
            self._subs[spec.name] = self.create_subscription(_message_class(spec.type), spec.name, cb, _qos(spec, cfg.queue_depth), raw=True)
        self.create_timer(0.5, self.writer.flush)
        self.get_logger().info(f"recording {len(self.specs)} topics into {cfg.output}")

    def _on_message(self, topic: str, data: bytes) -> None:
        """Write the message, then drain the subscription's queue without the executor's
        per-message overhead (the executor alone manages ~1-2k callbacks/s)."""
        write = self.writer.write_cdr
        write(topic, data, time.time_ns())
        sub = self._subs[topic]
        for _ in range(10000):
            with sub.handle:
                got = sub.handle.take_message(sub.msg_type, True)
            if got is None:
                return
            write(topic, got[0], time.time_ns())

    def close(self) -> None:
        """Finish the bag and log what was recorded."""
        self.writer.close()
        counts = ", ".join(f"{k}: {v}" for k, v in self.writer.counts.items())
        self.get_logger().info(f"recorded {sum(self.writer.counts.values())} messages into {self.config.output} ({counts})")


def main(args: list[str] | None = None) -> None:
    """Run the recorder until SIGINT/SIGTERM; the bag is always closed."""
    rclpy.init(args=args)
    node = None
    try:
        node = Recorder()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.close()
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
