"""How a twin instance starts a run it joins: from the run's start, its checkpoint, the measured pose, or rest.

The first block a twin instance sees of a run decides it (docs/twin.md, "The live session"):

| the first sample | start | ``restart`` alarm |
|---|---|---|
| the run's first (no checkpoint) | x = 0 (eq 5.2) | none |
| within one sample of the checkpoint (or earlier: a rewound source) | the checkpoint, exactly | WARN |
| later (samples missed), string pots present | the measured pose over ``POSE_WINDOW_S`` | ERROR, ``uncertain_from`` |
| later, no string pots | rest | ERROR, predictions invalid |

A restarted twin's subscriptions match the publishers one topic at a time, so its first blocks can come
without the string pots of a run that has them (seen: 1 in ~8 restarts, up to 3 s late). When the run
announces string pots, the start waits for them for up to ``POSE_WAIT_S`` of stamps (those samples are
lost, and counted in ``lost_s``) instead of starting from rest.

ROS-free; :class:`StartPlan` is driven by the session block by block.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ris_twin.twin.align import concat_blocks, select_rows
from ris_twin.twin.blocks import ERROR, WARN

if TYPE_CHECKING:
    from numpy.typing import NDArray

    from ris_twin.twin.blocks import InputBlock
    from ris_twin.twin.checkpoint import Checkpoint
    from ris_twin.twin.engine import TwinEngine

__all__ = ["POSE_WAIT_S", "POSE_WINDOW_S", "StartEvent", "StartPlan"]

POSE_WAIT_S = 5.0
"""A start from the measured pose waits this long (s of stamps) for the string pots of a run that has them."""

POSE_WINDOW_S = 0.2
"""A start from the measured pose fits this much of it first (s): see TwinEngine.state_from_pose
(0.1-0.2 s: rates within 1-11 mm/s on the VERTEQ-II-like record with lab noise; 0.4 s: 12-60 mm/s)."""


@dataclass(frozen=True, slots=True)
class StartEvent:
    """The ``restart`` alarm a start raises: level, message, values, stamp."""

    level: int
    message: str
    values: dict[str, str]
    stamp: float


@dataclass(slots=True)
class StartPlan:
    """The start of one twin instance in one run.

    Args:
        engine: the run's engine (resumed in place).
        run_id: named in the messages.
        rate_hz: the sample rate.
        gap_factor: a step above gap_factor / rate_hz means samples were missed.
    """

    engine: TwinEngine
    run_id: str
    rate_hz: float
    gap_factor: float
    pots_expected: bool = False
    """The run has string pots (its test_info says so): wait for them rather than start from rest."""
    floor: float = -np.inf
    """Stamps at or before this are an overlap to drop silently (a rewound source)."""
    _window: list[InputBlock] | None = None
    _what: str = ""
    _since: float = 0.0
    _wait_from: float | None = None
    _offsets: NDArray[np.float64] | None = field(default=None)

    @property
    def collecting(self) -> bool:
        """A measured-pose window is being collected."""
        return self._window is not None

    def first(self, block: InputBlock, ck: Checkpoint | None, t_start: float | None
              ) -> tuple[InputBlock, StartEvent | None]:
        """The rows of ``block`` to integrate and the alarm, for the instance's first block."""
        fin = block.t[np.isfinite(block.t)]
        if fin.size == 0:
            return block, None
        t1, dt, run = float(fin[0]), 1.0 / self.rate_hz, self.run_id[:8]
        late = t_start is not None and t1 > t_start + self.gap_factor * dt
        eng = self.engine
        if ck is not None and t1 <= ck.t + self.gap_factor * dt + 1e-9:
            eng.resume(ck.t, ck.ag, ck.state, ck.n_samples)
            self.floor = ck.t
            return select_rows(block, block.t > ck.t), StartEvent(
                WARN, f"the twin resumed run {run} from its checkpoint at t = {ck.t:.6f} s (instance "
                      f"{ck.instance[:8]}): no sample lost, the state is exact",
                {"resumed_at": repr(ck.t), "uncertain_from": "", "lost_s": "0"}, ck.t)
        if ck is None and not late:
            return block, None
        since = ck.t if ck is not None else float(t_start)  # type: ignore[arg-type]
        lost = t1 - since
        self._what = (f"the twin restarted in run {run}: {lost:.3f} s of samples missed after its checkpoint at "
                      f"t = {since:.6f} s" if ck is not None else
                      f"the twin joined run {run} late: {lost:.3f} s after its start at t = {since:.6f} s")
        self._since = since
        if eng.cfg.layout is not None and (block.string_pots is not None or self.pots_expected):
            self._offsets = None if ck is None else ck.state[6:] - eng.midway_balls(ck.state)
            self._window = []
            return self.more(block)
        return block, self._rest(t1, "no measured pose (no string pots)")

    def _none(self, block: InputBlock) -> InputBlock:
        return select_rows(block, np.zeros(block.t.shape[0], dtype=bool))

    def more(self, block: InputBlock) -> tuple[InputBlock, StartEvent | None]:
        """Collect POSE_WINDOW_S of measured poses, then start at the window's last sample."""
        assert self._window is not None  # noqa: S101
        if block.string_pots is None:  # the pots' subscription has not matched yet: wait (bounded), or rest
            fin = block.t[np.isfinite(block.t)]
            if fin.size == 0:
                return self._none(block), None
            t1 = float(fin[0])
            self._window = []
            self._wait_from = t1 if self._wait_from is None else self._wait_from
            if t1 - self._wait_from < POSE_WAIT_S:
                return self._none(block), None
            self._window = None
            return block, self._rest(t1, f"no string pots for {POSE_WAIT_S:g} s of samples (no measured pose)")
        self._window.append(block)
        n = sum(b.t.shape[0] for b in self._window)
        if n / self.rate_hz < POSE_WINDOW_S:
            return self._none(block), None
        win, self._window = concat_blocks(self._window), None
        start = self.engine.state_from_pose(win, self._offsets)
        if start is None:
            return win, self._rest(float(win.t[0]), "the measured pose could not be solved")
        t0, a0, y0 = start
        self.engine.resume(t0, a0, y0)
        balls = "midway" if self._offsets is None else "at the checkpoint's offsets"
        return select_rows(win, win.t > t0), StartEvent(
            ERROR, f"{self._what}; state re-initialised from the measured platform pose (string pots, {n} samples) "
                   f"at t = {t0:.6f} s, balls {balls}: predictions uncertain from t = {t0:.6f} s",
            {"uncertain_from": repr(t0), "lost_s": f"{t0 - self._since:.6f}", "start": "measured_pose"}, t0)

    def _rest(self, t1: float, why: str) -> StartEvent:
        return StartEvent(ERROR, f"{self._what}; {why}: started from rest at t = {t1:.6f} s: predictions invalid "
                                 f"from t = {t1:.6f} s until the platform is at rest",
                          {"uncertain_from": repr(t1), "lost_s": f"{t1 - self._since:.6f}", "start": "rest"}, t1)
