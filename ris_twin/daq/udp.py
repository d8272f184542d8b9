"""The Simulink UDP stream in: datagrams -> DAQ-stamped samples -> the contract's blocks. ROS-free.

A datagram is ``[counter] + k frames x C channels`` (``ChannelMap.datagram``: float64/float32, little-
or big-endian, an optional uint32/float64 leading counter of the first sample or of the datagram),
as Simulink Desktop Real-Time "Packet Output", Simulink Real-Time "Byte Packing" + "UDP Send" and
Instrument Control Toolbox "UDP Send" pack it. Three stages, each testable alone:

* :class:`DatagramDecoder`: bytes -> :class:`Packet` (first sample index, (k, C) frames, arrival
  time). A payload that is not a whole number of frames is *malformed*: counted, never raised. When
  the first ``refuse_after`` datagrams are all malformed the map does not describe the stream: a
  :class:`DaqError` names the field to fix (``frame_channels``, ``datagram.counter``, ``datagram.dtype``).
* :class:`SequenceTracker`: counters -> sample indices in strictly increasing order. Lost, duplicated,
  reordered (put back in order within ``window`` datagrams) and late (dropped: the twin takes only
  samples after its last one) datagrams are counted in :class:`Counts`; a counter that goes back by
  more than ``restart_back`` samples (or a run of datagrams that all stay behind) is a restarted
  Simulink model: :data:`RESTART`.
* :class:`BlockAssembler`: released samples, stamped t = index / rate (never the arrival clock), ->
  ``Zeroing`` -> blocks of exactly ``block_size`` samples (the last one of a segment may be shorter).

Written by hand: the framing is Simulink's, no library decodes it.
"""
from __future__ import annotations

import math
from collections import Counter
from dataclasses import asdict, dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from ris_twin.daq.channel_map import COUNTERS, DTYPES
from ris_twin.daq.errors import DaqError
from ris_twin.daq.zeroing import Zeroing

if TYPE_CHECKING:
    from numpy.typing import NDArray

    from ris_twin.daq.channel_map import ChannelMap

__all__ = ["RESTART", "BlockAssembler", "Counts", "DatagramDecoder", "Packet", "SequenceTracker"]

Blocks = dict[str, tuple[tuple[str, ...], "NDArray[np.float64]"]]
_U32 = 2**32


@dataclass(frozen=True, slots=True)
class Packet:
    """One decoded datagram: ``index`` of its first sample (None without a counter), ``frames`` (k, C)
    raw values, ``arrival`` (s, the receiver's monotonic clock: latency only, never a stamp)."""

    index: int | None
    frames: NDArray[np.float64]
    arrival: float

    @property
    def k(self) -> int:
        """Samples in the datagram."""
        return int(self.frames.shape[0])


class _Restart:
    def __repr__(self) -> str:
        return "RESTART"


RESTART = _Restart()
"""In :meth:`SequenceTracker.push` output: the packets before it end a run segment, those after start one."""


@dataclass(slots=True)
class Counts:
    """What the stream did so far (datagrams unless named ``*_samples``)."""

    datagrams: int = 0
    samples: int = 0
    malformed: int = 0
    lost: int = 0
    lost_samples: int = 0
    duplicated: int = 0
    reordered: int = 0
    late: int = 0
    late_samples: int = 0
    restarts: int = 0

    def as_dict(self) -> dict[str, int]:
        """The counts by name."""
        return asdict(self)

    @property
    def faults(self) -> int:
        """Datagrams that were not in order: malformed, lost, duplicated, reordered, late; and restarts."""
        return self.malformed + self.lost + self.duplicated + self.reordered + self.late + self.restarts


class DatagramDecoder:
    """Datagram bytes -> :class:`Packet` per the map's ``datagram`` format.

    Args:
        cmap: the channel map (C channels, dtype, byte order, counter).
        samples_per_datagram: k every datagram must have; 0 = any whole number of frames.
        refuse_after: this many malformed datagrams before the first good one = the map is wrong.
        counts: shared counts (a new one by default).
    """

    def __init__(self, cmap: ChannelMap, *, samples_per_datagram: int = 0, refuse_after: int = 16,
                 counts: Counts | None = None) -> None:
        fmt = cmap.datagram
        self.map, self.fmt, self.c = cmap, fmt, cmap.n_channels
        self.k_fixed, self.refuse_after = int(samples_per_datagram), int(refuse_after)
        self.counts = counts if counts is not None else Counts()
        self.good = 0
        self.bad_sizes: Counter[int] = Counter()
        self.last_bad = ""
        self._sdt, self._cdt, self._head = fmt.sample_dtype, fmt.counter_dtype, fmt.header_bytes
        self._frame = fmt.frame_bytes(self.c)
        self._ext: int | None = None  # the unwrapped uint32 counter

    def layout(self) -> str:
        """The expected layout in words: ``4 + k x 88 bytes (uint32 counter, k x 11 float64 little-endian)``."""
        k = str(self.k_fixed) if self.k_fixed else "k"
        head = f"{self._head} + " if self._head else ""
        what = f"{self.fmt.counter} counter, " if self._head else "no counter, "
        return (f"{head}{k} x {self._frame} bytes ({what}{k} x {self.c} {self.fmt.dtype} {self.fmt.byte_order}-endian"
                " values)")

    def decode(self, payload: bytes | memoryview, arrival: float) -> Packet | None:
        """One datagram; None when malformed (counted in ``counts.malformed``).

        Raises:
            DaqError: the first ``refuse_after`` datagrams were all malformed (see :meth:`mismatch`).
        """
        n = len(payload)
        body = n - self._head
        k = body // self._frame if body > 0 else 0
        if body <= 0 or body % self._frame or (self.k_fixed and k != self.k_fixed):
            self._bad(n, f"{n} bytes is not {self.layout()}")
            return None
        frames = np.frombuffer(payload, dtype=self._sdt, count=k * self.c, offset=self._head).reshape(k, self.c)
        index = None
        if self._cdt is not None:
            raw = np.frombuffer(payload, dtype=self._cdt, count=1)[0]
            if self.fmt.counter == "float64":
                v = float(raw)
                if not (math.isfinite(v) and 0 <= v < 2**53 and v == math.floor(v)):
                    self._bad(n, f"counter {v!r} is not a whole number >= 0")
                    return None
                index = int(v)
            else:
                index = self._unwrap(int(raw))
            if self.fmt.counter_unit == "datagram":
                index *= k
        self.good += 1
        return Packet(index, frames.astype(np.float64), arrival)

    def _unwrap(self, raw: int) -> int:
        if self._ext is None:
            self._ext = raw
        else:
            step = (raw - self._ext) % _U32
            self._ext += step - _U32 if step >= _U32 // 2 else step
        return self._ext

    def _bad(self, n: int, why: str) -> None:
        self.counts.malformed += 1
        self.last_bad = why
        if len(self.bad_sizes) < 64 or n in self.bad_sizes:
            self.bad_sizes[n] += 1
        if self.good == 0 and self.counts.malformed >= self.refuse_after:
            raise self.mismatch()

    def mismatch(self) -> DaqError:
        """The map does not describe the datagrams seen: the error names the field that would fit them."""
        size = self.bad_sizes.most_common(1)[0][0] if self.bad_sizes else 0
        fits = []
        for counter in COUNTERS:
            head = 0 if counter == "none" else np.dtype(counter).itemsize
            for dtype in DTYPES:
                item = np.dtype(dtype).itemsize
                body = size - head
                if body > 0 and body % item == 0:
                    fits.append((counter, dtype, body // item))
        fits.sort(key=lambda f: (f[0] != self.fmt.counter, f[1] != self.fmt.dtype))
        same_c = [f for f in fits if f[2] % self.c == 0]
        if same_c:
            counter, dtype, _n = same_c[0]
            field = "datagram.counter" if counter != self.fmt.counter else "datagram.dtype"
            hint = f"they fit {self.c} channels with counter {counter!r} and dtype {dtype!r}"
        else:
            field = "frame_channels"
            alt = [f"{n} {dtype} channels with counter {counter!r}" for counter, dtype, n in fits[:3]]
            hint = "at 1 sample per datagram they would be " + (" or ".join(alt) if alt else "no whole frame")
        value: Any = self.c if field == "frame_channels" else getattr(self.fmt, field.split(".")[1])
        return DaqError(field, value, f"the first {self.counts.malformed} datagrams ({size} bytes) never fit "
                        f"{self.layout()}: {hint}; fix the channel map or the Simulink packing", self.map.source)


class SequenceTracker:
    """Counters -> packets released in strictly increasing sample order (see the module doc).

    Args:
        window: out-of-order datagrams held while waiting for a missing one; when more arrive, the
            missing samples are lost (a late arrival afterwards is dropped and counted ``late``).
        restart_back: a counter this many samples behind the next expected one is a restart.
        restart_run: this many consecutive datagrams all behind (in sequence) are a restart too
            (a model restarted after a run shorter than ``restart_back``).
        counts: shared counts.
    """

    def __init__(self, *, window: int = 4, restart_back: int = 2048, restart_run: int = 32,
                 counts: Counts | None = None) -> None:
        self.window, self.restart_back, self.restart_run = int(window), int(restart_back), int(restart_run)
        self.counts = counts if counts is not None else Counts()
        self.next: int | None = None
        self._start = 0
        self.pending: dict[int, Packet] = {}
        self._gaps: list[tuple[int, int]] = []  # recent [start, end) declared lost
        self._behind: list[Packet] = []

    def push(self, p: Packet) -> list[Packet | _Restart]:
        """One packet; the packets released by it (index set), in order, maybe with :data:`RESTART`."""
        c = self.counts
        c.datagrams += 1
        if p.index is None:  # no counter: arrival order, from 0
            p = replace(p, index=self.next or 0)
            return [self._release(p)]
        i = p.index
        if self.next is None:
            self.next = self._start = i
        if i >= self.next:
            self._behind.clear()
            if i == self.next:
                if self.pending:
                    c.reordered += 1
                return [self._release(p), *self._drain()]
            if i in self.pending:
                c.duplicated += 1
                return []
            self.pending[i] = p
            return self._give_up() if len(self.pending) > self.window else []
        if i < self.next - self.restart_back:
            return self._restart([p])
        return self._behind_packet(p)

    def _behind_packet(self, p: Packet) -> list[Packet | _Restart]:
        c, i, k = self.counts, int(p.index), p.k  # type: ignore[arg-type]
        if i + k <= self._start:  # overtaken by the segment's first datagram: too late
            c.late += 1
            c.late_samples += k
            return []
        gap = next((g for g in self._gaps if g[0] <= i and i + k <= g[1]), None)
        if gap is not None:
            c.late += 1
            c.late_samples += k
            c.lost_samples -= k
            self._gaps.remove(gap)
            self._gaps += [g for g in ((gap[0], i), (i + k, gap[1])) if g[1] > g[0]]
            c.lost = max(0, c.lost - 1)  # it was counted lost when its gap was given up
            return []
        assert self.next is not None
        if i + k > self.next:  # overlaps the released end: keep only the new samples
            c.duplicated += 1
            cut = self.next - i
            return [self._release(Packet(self.next, p.frames[cut:], p.arrival)), *self._drain()]
        c.duplicated += 1
        last = self._behind[-1] if self._behind else None
        if last is not None and i == int(last.index) + last.k:  # type: ignore[arg-type]
            self._behind.append(p)
        else:
            self._behind = [p]
        if len(self._behind) >= self.restart_run:
            c.duplicated -= len(self._behind)
            return self._restart(self._behind)
        return []

    def poll(self, now: float, timeout_s: float) -> list[Packet | _Restart]:
        """Give up on a gap whose oldest held datagram arrived more than ``timeout_s`` before ``now``."""
        if self.pending and now - min(p.arrival for p in self.pending.values()) > timeout_s:
            return self.flush()
        return []

    def flush(self) -> list[Packet | _Restart]:
        """Release every held packet (the gaps before them are lost)."""
        out: list[Packet | _Restart] = []
        while self.pending:
            out += self._give_up()
        return out

    def _release(self, p: Packet) -> Packet:
        self.counts.samples += p.k
        self.next = int(p.index) + p.k  # type: ignore[arg-type]
        return p

    def _drain(self) -> list[Packet | _Restart]:
        out: list[Packet | _Restart] = []
        while self.next in self.pending:
            out.append(self._release(self.pending.pop(self.next)))  # type: ignore[arg-type]
        for j in [j for j in self.pending if j < self.next]:  # type: ignore[operator]
            self.pending.pop(j)  # overtaken by a longer datagram
            self.counts.duplicated += 1
        return out

    def _give_up(self) -> list[Packet | _Restart]:
        first = min(self.pending)
        assert self.next is not None
        missing = first - self.next
        k = max(1, self.pending[first].k)
        self.counts.lost_samples += missing
        self.counts.lost += max(1, round(missing / k))
        self._gaps = [*self._gaps[-31:], (self.next, first)]
        self.next = first
        return self._drain()

    def _restart(self, new: list[Packet]) -> list[Packet | _Restart]:
        out = self.flush()
        self.counts.restarts += 1
        self.counts.datagrams -= len(new)
        self.next, self._gaps, self._behind = None, [], []
        out.append(RESTART)
        for p in new:
            out += self.push(p)
        return out


class BlockAssembler:
    """Released packets -> the contract's blocks of ``block_size`` samples (stamp = index / rate).

    Args:
        cmap: the channel map. direction_deg: the loading direction. block_size: samples per block.
    """

    def __init__(self, cmap: ChannelMap, direction_deg: float, block_size: int = 64) -> None:
        if isinstance(block_size, bool) or not isinstance(block_size, int) or block_size < 1:
            raise DaqError("block_size", block_size, "must be an integer >= 1 (samples per block)", cmap.source)
        self.map, self.direction_deg, self.block_size = cmap, float(direction_deg), block_size
        self.zeroing = Zeroing(cmap, direction_deg)
        self._idx: list[tuple[int, int] | NDArray[np.float64]] = []  # (first index, k) per packet, or indices
        self._raw: list[NDArray[np.float64]] = []
        self._n = 0

    @property
    def buffered(self) -> int:
        """Samples not yet in a block (waiting for their block or for the zero)."""
        return self._n + self.zeroing.held

    def push(self, p: Packet) -> list[Blocks]:
        """One released packet; the blocks it completes (each: key -> (columns, (n, c)))."""
        self._idx.append((int(p.index), p.k))  # type: ignore[arg-type]
        self._raw.append(p.frames)
        self._n += p.k
        if self._n < self.block_size:
            return []
        idx, raw = self._indices(), np.concatenate(self._raw)
        m = (self._n // self.block_size) * self.block_size
        rest = self._n - m
        self._idx, self._raw, self._n = ([idx[m:]], [raw[m:]], rest) if rest else ([], [], 0)
        return self._split(self.zeroing.push(idx[:m] / self.map.sample_rate_hz, raw[:m]))

    def _indices(self) -> NDArray[np.float64]:
        return np.concatenate([np.arange(x[0], x[0] + x[1], dtype=np.float64) if isinstance(x, tuple) else x
                               for x in self._idx])

    def flush(self) -> list[Blocks]:
        """Everything buffered, as blocks (the last one shorter); the zero restarts with the next sample."""
        out: list[Blocks] = []
        if self._n:
            idx, raw = self._indices(), np.concatenate(self._raw)
            out += self._split(self.zeroing.push(idx / self.map.sample_rate_hz, raw))
        out += self._split(self.zeroing.flush())
        self._idx, self._raw, self._n = [], [], 0
        self.zeroing = Zeroing(self.map, self.direction_deg)
        return out

    def _split(self, streams: Blocks) -> list[Blocks]:
        if not streams:
            return []
        n = next(iter(streams.values()))[1].shape[0]
        return [{k: (cols, d[s:s + self.block_size]) for k, (cols, d) in streams.items()}
                for s in range(0, n, self.block_size)]
