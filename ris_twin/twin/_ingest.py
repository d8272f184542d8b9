"""Private: turn an input block into integration segments (drop bad samples, bridge gaps).

Rules (docs/twin.md): a sample whose stamp is not finite, or not strictly after the last accepted
stamp (duplicate, out of order), is dropped; a sample whose table acceleration is not finite (or
beyond ``MAX_ABS_ACCEL``) is missing (dropped, and bridged like a gap). A stamp step above
``gap_factor * dt`` is a gap: round(step/dt) - 1 samples are inserted at evenly spaced stamps with
the acceleration interpolated linearly between the samples on either side, so the integration stays
at the input rate and depends only on the accepted samples. A step above ``max_gap_s`` is not bridged:
the twin restarts from rest at the sample after it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ris_twin.twin.alarms import Issue
from ris_twin.twin.blocks import ERROR, WARN

if TYPE_CHECKING:
    from numpy.typing import NDArray

    from ris_twin.twin.blocks import InputBlock
    from ris_twin.twin.config import AlarmConfig

#: Table accelerations beyond this magnitude are treated as corrupt samples (m/s^2), 50 g.
MAX_ABS_ACCEL = 50.0 * 9.81


@dataclass(frozen=True, slots=True)
class Segment:
    """Rows to integrate: if ``init``, the first row (re)initialises the stepper (x = 0, no step).

    t (m,) stamps, a (m, 2) accelerations, src (m,) index of the input sample or -1 when bridged.
    """

    init: bool
    t: NDArray[np.float64]
    a: NDArray[np.float64]
    src: NDArray[np.int64]


def _fmt(x: float) -> str:
    return f"{x:.9g}"


def _count_issue(issues: list[Issue], mask: NDArray[np.bool_], t: NDArray[np.float64], fallback: float,
                 cause: str, what: str, level: int = WARN) -> None:
    n = int(mask.sum())
    if n == 0:
        return
    i = int(np.argmax(mask))
    if math.isfinite(t[i]):
        stamp = float(t[i])
    else:  # the stamp of the last good sample before it
        before = np.flatnonzero(np.isfinite(t[:i]))
        stamp = float(t[before[-1]]) if before.size else fallback
    issues.append(Issue(stamp, level, cause, f"{n} sample(s) {what} (first at index {i}, t = {_fmt(stamp)} s)",
                        {"count": str(n), "index": str(i), "t": _fmt(stamp)}))


def _bridge(prev_t: float, prev_a: NDArray[np.float64], ts: NDArray[np.float64], as_: NDArray[np.float64],
            src: NDArray[np.int64], dt: float, gap_factor: float, issues: list[Issue]
            ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
    steps = np.diff(np.concatenate([[prev_t], ts]))
    gap = steps > gap_factor * dt
    if not gap.any():
        return ts, as_, src
    extra = np.where(gap, np.maximum(np.rint(steps / dt).astype(np.int64) - 1, 1), 0)
    reps = extra + 1
    total = int(reps.sum())
    grp = np.repeat(np.arange(ts.shape[0]), reps)
    first = np.cumsum(reps) - reps
    j = np.arange(total) - first[grp] + 1          # 1..reps within each group
    frac = j / reps[grp]
    t_prev = np.concatenate([[prev_t], ts[:-1]])
    a_prev = np.vstack([prev_a[None, :], as_[:-1]])
    t_rows = t_prev[grp] + frac * steps[grp]
    a_rows = a_prev[grp] + frac[:, None] * (as_[grp] - a_prev[grp])
    real = j == reps[grp]
    t_rows[real], a_rows[real] = ts, as_             # the real samples exactly
    src_rows = np.full(total, -1, dtype=np.int64)
    src_rows[real] = src
    g = np.flatnonzero(gap)
    i0 = int(g[0])
    issues.append(Issue(float(ts[i0]), WARN, "gap",
                        f"{g.size} gap(s), first {_fmt(float(steps[i0]))} s before t = {_fmt(float(ts[i0]))} s; "
                        f"{int(extra.sum())} sample(s) bridged by linear interpolation",
                        {"count": str(g.size), "gap_s": _fmt(float(steps[i0])), "t": _fmt(float(ts[i0])),
                         "bridged": str(int(extra.sum()))}))
    return t_rows, a_rows, src_rows


def plan(block: InputBlock, last_t: float | None, last_a: NDArray[np.float64] | None, dt: float,
         cfg: AlarmConfig) -> tuple[list[Segment], list[Issue]]:
    """Split ``block`` into segments to integrate and the issues found (see the module docstring).

    Args:
        last_t, last_a: stamp and acceleration of the last accepted sample, None before the first
            (or when the next accepted sample must re-initialise).
    """
    issues: list[Issue] = []
    fallback = math.nan if last_t is None else last_t
    t, a = block.t, block.a
    if t.shape[0] == 0:
        issues.append(Issue(fallback, WARN, "empty_block", "empty input block", {}))
        return [], issues
    ok_t = np.isfinite(t)
    ok_a = np.isfinite(a).all(axis=1)
    ok_a[ok_a] = (np.abs(a[ok_a]) <= MAX_ABS_ACCEL).all(axis=1)
    _count_issue(issues, ~ok_t, t, fallback, "bad_stamp", "with a non-finite stamp dropped")
    _count_issue(issues, ok_t & ~ok_a, t, fallback, "bad_input",
                 "with a non-finite or out-of-range table acceleration dropped (bridged as a gap)")
    for name in ("d", "string_pots", "platform_accel"):
        arr = getattr(block, name)
        if arr is not None:
            _count_issue(issues, ok_t & ok_a & ~np.isfinite(arr).all(axis=1), t, fallback, f"bad_{name}",
                         f"with non-finite {name} (measured values missing)")
    cand = np.flatnonzero(ok_t & ok_a)
    if cand.size == 0:
        return [], issues
    tc = t[cand]
    # every sample against the largest stamp accepted so far, the last block's included (the rule
    # above; comparing only the first sample with last_t let a restarted clock's block through)
    prev = np.maximum.accumulate(np.concatenate([[-math.inf if last_t is None else last_t], tc]))[:-1]
    keep = tc > prev
    _count_issue(issues, tc == prev, tc, fallback, "duplicate_stamp", "with a duplicate stamp dropped")
    _count_issue(issues, tc < prev, tc, fallback, "out_of_order", "out of order dropped")
    acc_idx = cand[keep]
    if acc_idx.size == 0:
        return [], issues
    ts, as_ = t[acc_idx], a[acc_idx]
    segments: list[Segment] = []
    start = 0
    if last_t is None or last_a is None:
        prev_t, prev_a, init = float(ts[0]), as_[0], True
        start = 1
    else:
        prev_t, prev_a, init = last_t, last_a, False
    steps = np.diff(np.concatenate([[prev_t], ts[start:]]))
    restarts = (start + np.flatnonzero(steps > cfg.max_gap_s)).tolist()
    bounds = [start, *restarts, ts.shape[0]]
    for n, (lo, hi) in enumerate(zip(bounds[:-1], bounds[1:])):
        if n > 0:  # a restart at sample lo
            issues.append(Issue(float(ts[lo]), ERROR, "restart",
                                f"gap of {_fmt(float(ts[lo] - ts[lo - 1]))} s > max_gap_s = {_fmt(cfg.max_gap_s)} s: "
                                f"the twin restarted from rest at t = {_fmt(float(ts[lo]))} s",
                                {"gap_s": _fmt(float(ts[lo] - ts[lo - 1])), "t": _fmt(float(ts[lo]))}))
            prev_t, prev_a, init = float(ts[lo]), as_[lo], True
            lo += 1
        tr, ar, sr = _bridge(prev_t, prev_a, ts[lo:hi], as_[lo:hi], acc_idx[lo:hi], dt, cfg.gap_factor, issues)
        if init:
            i0 = lo - 1
            tr = np.concatenate([[ts[i0]], tr])
            ar = np.vstack([as_[i0][None, :], ar])
            sr = np.concatenate([[acc_idx[i0]], sr])
        if tr.shape[0]:
            segments.append(Segment(init, tr, ar, sr))
        init = False
        if hi > lo:
            prev_t, prev_a = float(ts[hi - 1]), as_[hi - 1]
    return segments, issues
