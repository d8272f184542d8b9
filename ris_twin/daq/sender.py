"""A stand-in for the lab's Simulink model: a test's samples as UDP datagrams. Plain Python.

:func:`pack` is the inverse of :class:`ris_twin.daq.udp.DatagramDecoder` (a roundtrip is tested for
every format); :func:`datagrams` cuts (n, C) raw frames into datagrams of k samples with their
counter; :class:`Faults` drops, duplicates and reorders them (seeded, and it says what it did);
:class:`Pacer` sends them in real time x ``rate`` or as fast as possible.
"""
from __future__ import annotations

import math
import socket
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ris_twin.daq.errors import DaqError

if TYPE_CHECKING:
    from collections.abc import Callable, Iterable, Iterator

    from numpy.typing import NDArray

    from ris_twin.daq.channel_map import DatagramFormat

__all__ = ["Datagram", "FaultLog", "Faults", "Pacer", "datagrams", "pack"]


@dataclass(frozen=True, slots=True)
class Datagram:
    """One datagram to send: ``seq`` its position in the stream, ``index`` its first sample, ``k``
    its samples, ``payload`` the bytes."""

    seq: int
    index: int
    k: int
    payload: bytes


def pack(fmt: DatagramFormat, frames: NDArray[np.float64], counter: int | None = None) -> bytes:
    """(k, C) frames (and the counter, required when the format has one) -> the datagram's bytes.

    Raises:
        DaqError: a counter missing or out of its type's range.
    """
    body = np.ascontiguousarray(frames, dtype=fmt.sample_dtype).tobytes()
    cdt = fmt.counter_dtype
    if cdt is None:
        return body
    if counter is None or counter < 0 or (fmt.counter == "uint32" and counter >= 2**32):
        raise DaqError("datagram.counter", counter, f"must be a {fmt.counter} value >= 0 for this format")
    return np.array([counter], dtype=cdt).tobytes() + body


def datagrams(fmt: DatagramFormat, raw: NDArray[np.float64], k: int, *, first_index: int = 0,
              first_seq: int = 0) -> Iterator[Datagram]:
    """(n, C) raw frames as datagrams of ``k`` samples (the last one shorter when k does not divide n).

    The counter is the first sample's index (``counter_unit: sample``) or the datagram's (``datagram``,
    ``first_index`` / k), a uint32 counter wrapping at 2**32 as Simulink's does.
    """
    if isinstance(k, bool) or not isinstance(k, int) or k < 1:
        raise DaqError("samples_per_datagram", k, "must be an integer >= 1")
    for j, s in enumerate(range(0, raw.shape[0], k)):
        index = first_index + s
        c = index if fmt.counter_unit == "sample" else index // k
        if fmt.counter == "uint32":
            c %= 2**32
        chunk = raw[s:s + k]
        yield Datagram(first_seq + j, index, chunk.shape[0], pack(fmt, chunk, c if fmt.counter != "none" else None))


@dataclass(slots=True)
class FaultLog:
    """What :class:`Faults` did, by datagram ``seq``."""

    dropped: list[int] = field(default_factory=list)
    duplicated: list[int] = field(default_factory=list)
    reordered: list[int] = field(default_factory=list)
    dropped_samples: int = 0


@dataclass(slots=True)
class Faults:
    """Injected network faults: each datagram is dropped with probability ``drop``, else sent twice
    with ``duplicate``, else held back behind the next ``depth`` (1..max_depth) datagrams with ``reorder``.

    Args:
        drop, duplicate, reorder: probabilities in [0, 1]. seed: the generator's seed.
        max_depth: how far a reordered datagram is held back (datagrams).
    """

    drop: float = 0.0
    duplicate: float = 0.0
    reorder: float = 0.0
    seed: int = 0
    max_depth: int = 2
    log: FaultLog = field(default_factory=FaultLog)

    def __post_init__(self) -> None:
        for name in ("drop", "duplicate", "reorder"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and 0.0 <= v <= 1.0):
                raise DaqError(name, v, "must be a probability in [0, 1]")
        if not 1 <= self.max_depth <= 1000:
            raise DaqError("max_depth", self.max_depth, "must be in [1, 1000] datagrams")

    def apply(self, stream: Iterable[Datagram]) -> Iterator[Datagram]:
        """The stream with the faults injected (recorded in :attr:`log`)."""
        rng = np.random.default_rng(self.seed)
        held: list[tuple[int, Datagram]] = []  # (datagrams still to pass, datagram)
        for d in stream:
            u = rng.random()
            out: list[Datagram] = []
            if u < self.drop:
                self.log.dropped.append(d.seq)
                self.log.dropped_samples += d.k
            elif u < self.drop + self.duplicate:
                self.log.duplicated.append(d.seq)
                out = [d, d]
            elif u < self.drop + self.duplicate + self.reorder:
                self.log.reordered.append(d.seq)
                held.append((int(rng.integers(1, self.max_depth + 1)), d))
            else:
                out = [d]
            for item in out:
                yield item
                held = [(n - 1, h) for n, h in held]
                while held and held[0][0] <= 0:
                    yield held.pop(0)[1]
        for _n, h in held:
            yield h


class Pacer:
    """Sends datagrams to ``host:port``: at ``rate`` x real time (a datagram leaves when its first
    sample's time, relative to the first datagram's, is due), or as fast as possible (``rate`` 0).

    Args:
        host, port: where to (127.0.0.1 and the udp_source's port).
        sample_rate_hz: the DAQ rate. rate: speed factor; 0 = as fast as possible.
        on_send: optional ``on_send(datagram, monotonic_time)`` after each send (benchmarks).
        clock, sleep: injectable for tests.
    """

    def __init__(self, host: str, port: int, sample_rate_hz: float, rate: float = 1.0, *,
                 on_send: Callable[[Datagram, float], None] | None = None,
                 clock: Callable[[], float] = time.monotonic, sleep: Callable[[float], None] = time.sleep) -> None:
        if not (isinstance(rate, (int, float)) and math.isfinite(rate) and 0.0 <= rate <= 1000.0):
            raise DaqError("rate", rate, "must be a speed factor in [0, 1000] (0 = as fast as possible)")
        self.addr, self.dt, self.rate = (host, int(port)), 1.0 / sample_rate_hz, float(rate)
        self.on_send, self.clock, self.sleep = on_send, clock, sleep
        self.sent = self.bytes = 0
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 4 * 1024 * 1024)

    def send(self, stream: Iterable[Datagram], *, stop: Callable[[], bool] = lambda: False) -> int:
        """Send every datagram (or until ``stop()``); the number sent.

        Raises:
            DaqError: the destination refuses datagrams (naming ``port``).
        """
        t0: float | None = None
        i0 = 0
        for d in stream:
            if stop():
                break
            if self.rate > 0:
                if t0 is None:
                    t0, i0 = self.clock(), d.index
                due = t0 + (d.index - i0) * self.dt / self.rate
                wait = due - self.clock()
                if wait > 0:
                    self.sleep(wait)
            try:
                self.sock.sendto(d.payload, self.addr)
            except ConnectionRefusedError:
                continue  # nothing listens yet: lost, as a real DAQ's datagram would be
            except OSError as exc:
                raise DaqError("port", f"{self.addr[0]}:{self.addr[1]}", f"cannot send there ({exc.strerror or exc})"
                               ) from None
            self.sent += 1
            self.bytes += len(d.payload)
            if self.on_send is not None:
                self.on_send(d, self.clock())
        return self.sent

    def close(self) -> None:
        """Close the socket."""
        self.sock.close()
