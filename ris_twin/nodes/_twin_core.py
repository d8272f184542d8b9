"""The twin node's ROS-free core: stream alignment, the engine, node-level health, the latest output.

The engine owns every alarm rule on samples (bad values, gaps, impacts, margins); this core adds the
two health conditions only the node can see: a stream that stops (wall time) and a block that cannot
be decoded. It never raises on input.
"""
from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING

from ris_twin.errors import RisTwinError
from ris_twin.model import bearing_positions
from ris_twin.nodes._align import InputAligner, StreamError
from ris_twin.twin.test_info import parse_info
from ris_twin.twin import AlarmEvent, TwinConfig, TwinEngine, default_layout

if TYPE_CHECKING:
    from collections.abc import Sequence

    import numpy as np
    from numpy.typing import NDArray

    from ris_twin.model import PlatformParams
    from ris_twin.nodes._config import TwinNodeConfig
    from ris_twin.twin import OutputBlock

__all__ = ["TwinCore"]

HOLD_S = 0.25
"""Table rows wait at most this long (wall time) for their sensor rows."""


class TwinCore:
    """Feeds aligned blocks to a TwinEngine and keeps what the node publishes."""

    def __init__(self, cfg: TwinNodeConfig) -> None:
        self.cfg = cfg
        self._platform: PlatformParams = cfg.platform
        self._direction = cfg.direction_deg
        self._rate = cfg.sample_rate_hz
        self._engine: TwinEngine | None = None
        self._aligner = InputAligner()
        self._health: AlarmEvent | None = None
        self.status: dict[str, AlarmEvent] = {}
        self.latest: OutputBlock | None = None
        self.new_events: list[AlarmEvent] = []
        self.last_input_wall = math.nan
        self.last_t = math.nan
        self.ended = False
        self.n_samples = 0

    @property
    def engine(self) -> TwinEngine:
        """The engine, built at the first sample (after test_info had its chance)."""
        if self._engine is None:
            layout = default_layout(self._platform, self._direction)
            tc = TwinConfig(params=self._platform, sample_dt=1.0 / self._rate, direction_deg=self._direction,
                            alarms=self.cfg.alarm_config(), layout=layout)
            self._engine = TwinEngine(tc)
        return self._engine

    @property
    def platform(self) -> PlatformParams:
        """The platform being twinned."""
        return self._platform

    def bearing_xy(self) -> NDArray[np.float64]:
        """(n, 2) bowl centres xi_i in the top frame (m)."""
        return bearing_positions(self._platform)

    def test_info(self, text: str) -> str | None:
        """Adopt the platform of a test_info before the first sample; a log line if it changed anything."""
        info = parse_info(text)
        if info is None or not self.cfg.from_test_info or self._engine is not None:
            return None
        self._platform, self._direction, self._rate = info
        return (f"twinning the platform of /ris/test_info: N = {self._platform.n_cabinets}, e = "
                f"({self._platform.ecc_x}, {self._platform.ecc_y}) m, direction {self._direction} deg, "
                f"{self._rate} Hz")

    def columns(self) -> list[str]:
        """Columns of /ris/twin/block."""
        return list(self.engine.columns())

    def push(self, key: str, columns: Sequence[str], data: NDArray[np.float64],
             expected: Sequence[str]) -> list[OutputBlock]:
        """One decoded block of stream ``key``; the output blocks it completes."""
        self.last_input_wall = time.monotonic()
        if self._health is not None and self._health.level > 0 and "no input" in self._health.message:
            self._set_health(0, "input resumed", {})
        if data.shape[0] == 0:
            return self.flush() if key == "table_motion" else []
        if key == "table_motion":
            self.ended = False
        try:
            self._aligner.push(key, columns, data)
        except StreamError as exc:
            self.bad_block(str(exc))
            return []
        return self._drain(expected, force=False)

    def flush(self) -> list[OutputBlock]:
        """End of the input: process every buffered row."""
        self.ended = True
        return self._drain((), force=True)

    def poll(self, expected: Sequence[str], dead_s: float) -> list[OutputBlock]:
        """Timer work: release held rows, raise the dead-input alarm."""
        out: list[OutputBlock] = []
        idle = time.monotonic() - self.last_input_wall
        if self._aligner.pending and idle > HOLD_S:
            out = self._drain(expected, force=True)
        already = self._health is not None and "no input" in self._health.message
        if not self.ended and idle > dead_s and not already:  # another health error does not mask a dead source
            self._set_health(2, f"no input for {idle:.1f} s (> {dead_s:g} s): table source dead?",
                             {"idle_s": f"{idle:.3f}", "limit_s": f"{dead_s:g}"})
        return out

    def bad_block(self, why: str) -> None:
        """A block that could not be decoded or aligned: health error, the stream goes on."""
        self._set_health(2, f"malformed input block: {why}", {"reason": why})

    def _drain(self, expected: Sequence[str], *, force: bool) -> list[OutputBlock]:
        out = []
        while (block := self._aligner.pop(expected, force=force)) is not None:
            try:
                res = self.engine.process(block)
            except (RisTwinError, ValueError) as exc:
                self.bad_block(f"engine refused the block: {exc}")
                continue
            self._take(res)
            out.append(res)
        return out

    def _take(self, res: OutputBlock) -> None:
        self.new_events.extend(res.events)
        self.status = dict(res.status)
        if self._health is not None and self._health.level >= self.status["health"].level:
            self.status["health"] = self._health
        if len(res):
            self.latest, self.last_t = res, float(res.t[-1])
            self.n_samples += len(res)

    def _set_health(self, level: int, message: str, values: dict[str, str]) -> None:
        ev = AlarmEvent("health", level, self.last_t, message, values)
        self._health = ev if level > 0 else None
        self.status["health"] = ev
        self.new_events.append(ev)
