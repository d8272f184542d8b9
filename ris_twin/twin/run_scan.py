"""The first walk over a recorded run's bag (:func:`scan_run`): block shapes, stamp ranges, test_info
and topics, read from the raw CDR bytes without decoding the samples (:func:`block_head`,
:func:`header_stamp`). The second walk, which decodes, is :mod:`ris_twin.twin.recorded`'s."""
from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rosbags.typesys import Stores, get_typestore

from ris_twin.io import BagError, load_contract, open_bag

__all__ = ["BLOCK_KEYS", "POSE_KEYS", "RunScan", "block_head", "contract_names", "header_stamp", "open_strict",
           "scan_run", "scan_walk", "topic_types"]

BLOCK_KEYS = ("table_motion", "string_pots", "platform_accel", "twin_block")
POSE_KEYS = ("measured_pose",)


def block_head(raw: bytes) -> tuple[int, int, float, float] | None:
    """(k, c, first stamp, last stamp) of a Float64MultiArray block from its CDR bytes, without
    decoding it (the stamps are NaN for an empty block); None if malformed.

    CDR (little or big endian by the encapsulation header): layout.dim is a sequence of
    (string label, uint32 size, uint32 stride), then uint32 data_offset and the float64 sequence
    (uint32 length, then the values 8-aligned); strings are uint32 length (with the NUL) + bytes;
    alignment is relative to the end of the 4-byte header.
    """
    if len(raw) < 12:  # noqa: PLR2004
        return None
    order = "<" if raw[1] == 1 else ">"
    off = 4

    def u32() -> int:
        nonlocal off
        off += (-(off - 4)) % 4
        (v,) = struct.unpack_from(order + "I", raw, off)
        off += 4
        return int(v)

    try:
        if u32() != 2:  # noqa: PLR2004
            return None
        sizes = []
        for _ in range(2):
            n = u32()  # the label's length (not `off += u32()`: u32 moves `off` itself)
            off += n
            sizes.append(u32())
            u32()  # stride
        k, c = sizes
        u32()  # data_offset
        if u32() < k * c or k == 0 or c == 0:
            return (k, c, math.nan, math.nan) if k * c == 0 else None
        off += (-(off - 4)) % 8
        (t0,) = struct.unpack_from(order + "d", raw, off)
        (t1,) = struct.unpack_from(order + "d", raw, off + 8 * (k - 1) * c)
        return k, c, float(t0), float(t1)
    except struct.error:
        return None


def header_stamp(raw: bytes) -> float:
    """The header stamp (s) of a message that starts with std_msgs/Header, from its CDR bytes."""
    if len(raw) < 12:  # noqa: PLR2004
        return math.nan
    sec, nsec = struct.unpack_from(("<" if raw[1] == 1 else ">") + "iI", raw, 4)
    return sec + nsec * 1e-9


@dataclass(frozen=True, slots=True)
class RunScan:
    """What the first walk over a bag learns from the raw bytes, decoding nothing but test_info.

    Attributes:
        topics: name -> ROS type of every topic of the bag.
        shapes: block key -> (rows, columns) summed over its blocks.
        first, last: stamped key (blocks and measured_pose) -> first / last sample stamp (s).
        info_text: the /ris/test_info JSON text (the last one), or None.
        warnings: what went wrong while walking.
    """

    topics: dict[str, str]
    shapes: dict[str, tuple[int, int]]
    first: dict[str, float]
    last: dict[str, float]
    info_text: str | None
    warnings: tuple[str, ...] = ()


def topic_types(reader: Any) -> dict[str, str]:
    """Topic name -> ROS type of every channel the reader's last walk saw."""
    return {ch.topic: (sc.schemas[ch.schema_id].name if ch.schema_id in sc.schemas else "")
            for sc in reader.scans.values() for ch in sc.channels.values()}


def scan_walk(reader: Any, names: dict[str, str], ts: Any) -> RunScan:
    rows: dict[str, list[int]] = {}
    first: dict[str, float] = {}
    last: dict[str, float] = {}
    info: str | None = None
    warn: list[str] = []
    try:
        for topic, _ns, raw in reader.read(raw=True):  # all topics: read(topics=) would walk once more to check them
            key = names.get(topic)
            if key is None:
                continue
            if key == "test_info":
                try:
                    info = ts.deserialize_cdr(raw, "std_msgs/msg/String").data
                except Exception:  # noqa: BLE001, S112 - the second walk reports undecodable messages
                    continue
                continue
            if key in POSE_KEYS:
                t0 = t1 = header_stamp(raw)
            else:
                head = block_head(raw)
                if head is None:
                    continue
                r = rows.setdefault(key, [0, head[1]])
                r[0] += head[0]
                t0, t1 = head[2], head[3]
            if math.isfinite(t0):
                first[key] = min(first.get(key, t0), t0)
            if math.isfinite(t1):
                last[key] = max(last.get(key, t1), t1)
    except BagError as exc:
        warn.append(f"bag read stopped early: {exc}")
    topics = topic_types(reader)
    return RunScan(topics, {k: (v[0], v[1]) for k, v in rows.items()}, first, last, info, tuple(warn))


def contract_names() -> dict[str, str]:
    c = load_contract()
    return {c.topic(k).name: k for k in (*BLOCK_KEYS, *POSE_KEYS, "test_info", "alarms")}


def open_strict(path: str | Path) -> Any:
    return open_bag(path, strict=True)


def scan_run(path: str | Path) -> RunScan:
    """The first walk alone (block shapes, stamp ranges, test_info, topics) of a bag.

    Raises:
        BagError: no such bag.
    """
    return scan_walk(open_strict(path), contract_names(), get_typestore(Stores.ROS2_JAZZY))
