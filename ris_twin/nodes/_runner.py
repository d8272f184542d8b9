"""The live runner's own node: prints alarms as they are raised, keeps the twin's rows for the summary."""
from __future__ import annotations

import threading
from collections.abc import Callable

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray

from ris_twin.io import BlockError, decode_block, load_contract
from ris_twin.nodes._qos import qos_profile

__all__ = ["RunnerNode"]

LEVELS = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}


class RunnerNode(Node):
    """Subscribes to /ris/twin/alarms and /ris/twin/block."""

    def __init__(self, echo: Callable[[str], None], **kw: object) -> None:
        super().__init__("ris_live_runner", **kw)  # type: ignore[arg-type]
        c = load_contract()
        self.contract = c
        self.echo = echo
        self.lock = threading.Lock()
        self.rows: list[np.ndarray] = []
        self.columns: tuple[str, ...] = ()
        self.ended = False
        self.levels: dict[str, int] = {}
        self.raised: list[tuple[str, int, str, str]] = []
        tb, al = c.topic("twin_block"), c.topic("alarms")
        self.create_subscription(Float64MultiArray, tb.name, self._on_block, qos_profile(tb, depth=1000))
        self.create_subscription(DiagnosticArray, al.name, self._on_alarms, qos_profile(al))

    def _on_block(self, msg: Float64MultiArray) -> None:
        try:
            cols, data = decode_block(msg)
        except BlockError:
            return
        with self.lock:
            if data.shape[0] == 0:
                self.ended = True
            else:
                self.columns = cols
                self.rows.append(data)
                self.ended = False

    def _on_alarms(self, msg: DiagnosticArray) -> None:
        for st in msg.status:
            kind = st.name.removeprefix("ris_twin/")
            level = int.from_bytes(st.level, "little") if isinstance(st.level, bytes) else int(st.level)
            if self.levels.get(kind, 0) != level:
                stamp = next((kv.value for kv in st.values if kv.key == "stamp"), "")
                self.levels[kind] = level
                if level > 0:
                    self.raised.append((kind, level, stamp, st.message))
                self.echo(f"[alarm] t = {stamp or '?'} s  {kind}: {LEVELS.get(level, level)}  {st.message}")

    def table(self) -> tuple[tuple[str, ...], np.ndarray]:
        """The twin's rows received so far."""
        with self.lock:
            return self.columns, (np.vstack(self.rows) if self.rows else np.empty((0, len(self.columns))))
