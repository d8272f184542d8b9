"""A linear, fault-tolerant walk over the records of one MCAP file (used by the reader and recovery).

It never trusts the summary: it reads records front to back, opens every chunk (checking its CRC),
and stops at the first record that is cut short or unreadable, remembering the offset and why.
Damaged chunks whose length is intact are skipped and reported; reading continues after them.
"""
from __future__ import annotations

import zlib
from dataclasses import dataclass, field
from io import BytesIO
from typing import TYPE_CHECKING

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Footer, Header, Message, Metadata, Schema

if TYPE_CHECKING:
    from collections.abc import Iterator
    from pathlib import Path

try:
    import zstandard
except ImportError:  # pragma: no cover - mcap depends on it
    zstandard = None
try:
    import lz4.frame as lz4frame
except ImportError:  # pragma: no cover
    lz4frame = None

__all__ = ["MAGIC", "Problem", "Scan", "scan"]

MAGIC = b"\x89MCAP0\r\n"
_MAX_RECORD = 1 << 32


@dataclass(slots=True)
class Problem:
    """Where and why reading stopped or skipped."""

    offset: int
    what: str


@dataclass(slots=True)
class Scan:
    """What a walk found: header, schemas and channels by id, and problems (in file order)."""

    header: Header | None = None
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    metadata: list[Metadata] = field(default_factory=list)
    problems: list[Problem] = field(default_factory=list)
    complete: bool = False  # a footer and the closing magic were read
    end_offset: int = 0  # first byte not read as a good record
    size: int = 0  # file size in bytes
    partial_chunk: tuple[int, int] | None = None  # (start, end) log time of a chunk cut short


def _chunk_records(chunk: Chunk) -> Iterator[tuple[int, int, bytes]]:
    if chunk.compression == "zstd":
        data = zstandard.decompress(chunk.data, max_output_size=chunk.uncompressed_size)
    elif chunk.compression == "lz4":
        data = lz4frame.decompress(chunk.data)
    elif chunk.compression == "":
        data = chunk.data
    else:
        raise ValueError(f"unsupported chunk compression {chunk.compression!r}")
    if len(data) != chunk.uncompressed_size:
        raise ValueError(f"chunk decompresses to {len(data)} bytes, expected {chunk.uncompressed_size}")
    if chunk.uncompressed_crc and zlib.crc32(data) != chunk.uncompressed_crc:
        raise ValueError("chunk CRC mismatch")
    pos, n = 0, len(data)
    while pos < n:
        if pos + 9 > n:
            raise ValueError("record header cut short inside chunk")
        op = data[pos]
        length = int.from_bytes(data[pos + 1 : pos + 9], "little")
        if pos + 9 + length > n:
            raise ValueError("record cut short inside chunk")
        yield op, length, data[pos + 9 : pos + 9 + length]
        pos += 9 + length


def _parse(op: int, length: int, body: bytes) -> Schema | Channel | Message | Metadata | None:
    s = ReadDataStream(BytesIO(body))
    if op == Opcode.MESSAGE:
        return Message.read(s, length)
    if op == Opcode.SCHEMA:
        return Schema.read(s)
    if op == Opcode.CHANNEL:
        return Channel.read(s)
    if op == Opcode.METADATA:
        return Metadata.read(s)
    return None


def scan(path: Path, result: Scan) -> Iterator[tuple[int, Message]]:
    """Yield ``(record_offset, message)`` for every readable message of ``path`` in file order.

    Schemas, channels, metadata and problems accumulate in ``result`` as they are met (a message's
    channel is always known before the message is yielded, if the file defines it at all).
    """
    with path.open("rb") as f:
        if f.read(8) != MAGIC:
            result.problems.append(Problem(0, "not an MCAP file (bad magic)"))
            return
        f.seek(0, 2)
        size = f.tell()
        result.size = size
        off = 8
        f.seek(off)
        while True:
            result.end_offset = off
            head = f.read(9)
            if not head:
                result.problems.append(Problem(off, "file ends without a footer (writer did not finish)"))
                return
            if len(head) < 9:
                result.problems.append(Problem(off, "record header cut short (file truncated)"))
                return
            op, length = head[0], int.from_bytes(head[1:], "little")
            if length > _MAX_RECORD or off + 9 + length > size:
                if op == Opcode.CHUNK and off + 9 + 16 <= size:  # the chunk's time range comes first
                    t = f.read(16)
                    result.partial_chunk = (int.from_bytes(t[:8], "little"), int.from_bytes(t[8:], "little"))
                result.problems.append(Problem(off, f"record (opcode 0x{op:02x}, {length} bytes) runs past the end of the file (truncated or corrupt)"))
                return
            body = f.read(length)
            if op == Opcode.FOOTER:
                Footer.read(ReadDataStream(BytesIO(body)))
                if f.read(8) != MAGIC:
                    result.problems.append(Problem(off + 9 + length, "closing magic missing after the footer"))
                else:
                    result.complete = True
                result.end_offset = off + 9 + length
                return
            try:
                if op == Opcode.HEADER:
                    result.header = Header.read(ReadDataStream(BytesIO(body)))
                elif op == Opcode.CHUNK:
                    chunk = Chunk.read(ReadDataStream(BytesIO(body)))
                    msgs = []
                    for cop, clen, cbody in _chunk_records(chunk):
                        rec = _parse(cop, clen, cbody)
                        if isinstance(rec, Message):
                            msgs.append(rec)
                        else:
                            _note(rec, result)
                    for m in msgs:
                        yield off, m
                else:
                    rec = _parse(op, length, body)
                    if isinstance(rec, Message):
                        yield off, rec
                    else:
                        _note(rec, result)
            except (ValueError, KeyError, UnicodeDecodeError, zlib.error, RuntimeError) as exc:
                result.problems.append(Problem(off, f"damaged record (opcode 0x{op:02x}) skipped: {exc}"))
            except Exception as exc:  # zstandard.ZstdError and other decoder errors  # noqa: BLE001
                result.problems.append(Problem(off, f"damaged record (opcode 0x{op:02x}) skipped: {type(exc).__name__}: {exc}"))
            off += 9 + length


def _note(rec: Schema | Channel | Metadata | None, result: Scan) -> None:
    if isinstance(rec, Schema):
        result.schemas[rec.id] = rec
    elif isinstance(rec, Channel):
        result.channels[rec.id] = rec
    elif isinstance(rec, Metadata):
        result.metadata.append(rec)
