"""Read ROS 2 MCAP bags (a bare .mcap, a split set, or a rosbag2 bag directory) without rclpy.

Reading is a linear walk over every record (``_scan.py``): a file cut short by a killed writer
or damaged in the middle yields every message that is still readable, then raises (or, with
``strict=False``, logs) a :class:`BagError` naming the file and the byte offset.
"""
from __future__ import annotations

import logging
import re
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
import yaml

from ris_twin.io._scan import MAGIC, Scan, scan
from ris_twin.io._typestore import typestore
from ris_twin.io.blocks import decode_block
from ris_twin.io.errors import BagError, BlockError, NotMcapError

if TYPE_CHECKING:
    from collections.abc import Iterable, Iterator
    from types import TracebackType

    from numpy.typing import NDArray

__all__ = ["BagReader", "BagTopic", "bag_files", "check_mcap", "open_bag"]

log = logging.getLogger(__name__)
_INDEX_RE = re.compile(r"_(\d+)\.mcap$")


class BagTopic(NamedTuple):
    """A topic of a bag: ROS type and message count (counted over readable messages)."""

    type: str
    count: int


def bag_files(path: str | Path) -> list[Path]:
    """The .mcap files of a bag: the file itself, or a directory's files (metadata.yaml order, else
    by split index).

    Raises:
        BagError: no such path, or a directory without .mcap files.
    """
    p = Path(path)
    if p.is_file():
        return [p]
    if not p.is_dir():
        raise BagError("path", str(p), "no such bag file or directory", str(p))
    meta = p / "metadata.yaml"
    if meta.is_file():
        try:
            info = yaml.safe_load(meta.read_text(encoding="utf-8"))["rosbag2_bagfile_information"]
            files = [p / Path(x).name for x in info["relative_file_paths"]]
            if files and all(f.is_file() for f in files):
                return files
        except (yaml.YAMLError, KeyError, TypeError):
            log.warning("%s: unreadable metadata.yaml; using the .mcap files found", meta)
    found = sorted(p.glob("*.mcap"), key=lambda f: (int(m.group(1)) if (m := _INDEX_RE.search(f.name)) else -1, f.name))
    if not found:
        raise BagError("path", str(p), "directory holds no .mcap files", str(p))
    return found


def check_mcap(path: Path) -> None:
    """Raise unless ``path`` starts with the MCAP magic (a file cut short after it is still MCAP).

    Raises:
        NotMcapError: an empty file, or one without the magic (names the file and its size).
    """
    size = path.stat().st_size
    with path.open("rb") as fh:
        head = fh.read(len(MAGIC))
    if head != MAGIC:
        raise NotMcapError(str(path), size)


class BagReader:
    """An open bag; see :func:`open_bag`."""

    def __init__(self, path: str | Path, *, strict: bool = True) -> None:
        self.path = Path(path)
        self.files = bag_files(self.path)
        for f in self.files:
            check_mcap(f)
        self.strict = strict
        self.scans: dict[Path, Scan] = {}
        self._topics: dict[str, BagTopic] | None = None

    def __enter__(self) -> BagReader:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        return None

    def _walk(self, *, decode: bool, names: set[str] | None, start_ns: int | None, strict: bool) -> Iterator[tuple[str, str, int, int, Any]]:
        """Yield (topic, type, log_ns, publish_ns, msg-or-bytes); raise/log problems at the end."""
        ts = typestore()
        problems: list[BagError] = []
        for f in self.files:
            result = Scan()
            self.scans[f] = result
            n = 0
            for _off, m in scan(f, result):
                ch = result.channels.get(m.channel_id)
                if ch is None or (names is not None and ch.topic not in names) or (start_ns is not None and m.log_time < start_ns):
                    continue
                schema = result.schemas.get(ch.schema_id)
                typ = schema.name if schema else ""
                data: Any = m.data
                if decode:
                    try:
                        data = ts.deserialize_cdr(m.data, typ)
                    except Exception as exc:  # noqa: BLE001 - any decoder failure names the record
                        problems.append(BagError(f"message {n} on {ch.topic}", typ, f"cannot be decoded: {exc}", str(f)))
                        continue
                n += 1
                yield ch.topic, typ, m.log_time, m.publish_time, data
            # `bag recover` helps only an MCAP cut short (magic there, footer missing); a damaged record
            # inside a complete file was skipped and the rest read
            advice = "; messages before it were read (`ris-twin bag recover` keeps them in a valid file)" \
                if not result.complete else "; the other records were read"
            for p in result.problems:
                problems.append(BagError("offset", p.offset, f"{p.what}{advice}", str(f)))
        for err in problems:
            if strict:
                raise err
            log.warning("%s", err)

    def topics(self) -> dict[str, BagTopic]:
        """Topic name -> (type, message count) over all files."""
        if self._topics is None:
            counts: dict[str, list[Any]] = {}
            for topic, typ, _l, _p, _d in self._walk(decode=False, names=None, start_ns=None, strict=False):
                counts.setdefault(topic, [typ, 0])[1] += 1
            for s in self.scans.values():  # channels without messages still count as topics
                for ch in s.channels.values():
                    sch = s.schemas.get(ch.schema_id)
                    counts.setdefault(ch.topic, [sch.name if sch else "", 0])
            self._topics = {k: BagTopic(v[0], v[1]) for k, v in counts.items()}
        return dict(self._topics)

    def require(self, topics: Iterable[str]) -> None:
        """Raise unless every topic is in the bag.

        Raises:
            BagError: lists the missing topics and the ones present.
        """
        present = self.topics()
        missing = [t for t in topics if t not in present]
        if missing:
            have = ", ".join(f"{k} ({v.type}, {v.count})" for k, v in sorted(present.items())) or "none"
            raise BagError("topics", missing, f"missing from the bag; present: {have}", str(self.path))

    def read(self, topics: Iterable[str] | None = None, start_ns: int | None = None, *, raw: bool = False) -> Iterator[tuple[str, int, Any]]:
        """Yield ``(topic, log_time_ns, msg)`` in file order.

        Args:
            topics: topic names to read (default all); names not in the bag raise.
            start_ns: skip messages logged before this time.
            raw: yield the CDR bytes instead of decoded (rosbags) message objects.

        Raises:
            BagError: requested topics missing; after the readable messages, a truncated or
                damaged file (strict) naming file and offset; an undecodable message.
        """
        names = None
        if topics is not None:
            names = set(topics)
            self.require(sorted(names))
        for topic, _typ, log_ns, _pub, data in self._walk(decode=not raw, names=names, start_ns=start_ns, strict=self.strict):
            yield topic, log_ns, data

    def read_blocks(self, topic: str) -> tuple[tuple[str, ...], NDArray[np.float64]]:
        """All sample blocks of ``topic`` concatenated: ``(columns, data (sum k, c))``.

        Raises:
            BagError: topic missing (see :meth:`read`).
            BlockError: a malformed block, or columns changing between messages.
        """
        cols: tuple[str, ...] | None = None
        parts: list[NDArray[np.float64]] = []
        for i, (_t, _l, msg) in enumerate(self.read([topic])):
            c, a = decode_block(msg, source=f"{self.path} {topic} message {i}")
            if cols is None:
                cols = c
            elif c != cols:
                raise BlockError(f"{topic} message {i} columns", list(c), f"differ from the first message's {list(cols)}", str(self.path))
            parts.append(a)
        if cols is None:
            return (), np.zeros((0, 0))
        return cols, np.concatenate(parts, axis=0)


def open_bag(path: str | Path, *, strict: bool = True) -> BagReader:
    """Open a bag for reading (use as a context manager).

    Args:
        path: a .mcap file or a bag directory (metadata.yaml optional).
        strict: raise a :class:`BagError` for a truncated/damaged file after yielding what is
            readable (default); False logs a warning instead.

    Raises:
        BagError: no such path, or no .mcap files in the directory.
        NotMcapError: a file that is not MCAP at all (empty, or no MCAP magic), whatever ``strict``.
    """
    return BagReader(path, strict=strict)
