"""BagWriter: ROS 2 MCAP bags (rosbag2 layout) from plain Python/numpy data or CDR bytes, without rclpy.

Each file has profile ``ros2``, one schema per type (encoding ``ros2msg``, rosbag2's concatenated
``.msg`` text), one channel per topic (encoding ``cdr``, metadata ``offered_qos_profiles`` and
``topic_type_hash``), zstd chunks closed at least every ``flush_interval_s`` of wall time (so a
killed writer loses at most that much), a ``rosbag2`` metadata record and a full summary/index on
close. A bag directory also gets rosbag2's ``metadata.yaml``; see docs/io.md.
"""
from __future__ import annotations

import time
from importlib.metadata import version as _pkg_version
from pathlib import Path
from typing import TYPE_CHECKING, Any

from mcap.writer import CompressionType
from mcap.writer import Writer as _McapWriter

from ris_twin import __version__ as _ris_version
from ris_twin.io._msgdefs import SCHEMA_ENCODING, message_definition
from ris_twin.io._rosbag2 import FileStats, TopicStats, bag_metadata, dump, qos_yaml
from ris_twin.io._typestore import serialize, type_hash
from ris_twin.io.blocks import encode_block
from ris_twin.io.contract import TopicContract
from ris_twin.io.errors import BagError

if TYPE_CHECKING:
    from types import TracebackType

    import numpy as np
    from numpy.typing import NDArray

    from ris_twin.io.contract import QosSpec

__all__ = ["LIBRARY", "BagWriter"]

LIBRARY = f"ris_twin/{_ris_version}; mcap-python/{_pkg_version('mcap')}"
_COMPRESSION = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}


class _File:
    """One open .mcap file with its schema and channel ids."""

    def __init__(self, path: Path, chunk_size: int, compression: CompressionType) -> None:
        self.path = path
        self.stream = path.open("wb")
        self.mcap = _McapWriter(self.stream, chunk_size=chunk_size, compression=compression)
        self.mcap.start(profile="ros2", library=LIBRARY)
        self.schemas: dict[str, int] = {}
        self.channels: dict[str, int] = {}
        self.stats = FileStats(path.name)

    def channel(self, topic: TopicStats) -> int:
        cid = self.channels.get(topic.name)
        if cid is None:
            sid = self.schemas.get(topic.type)
            if sid is None:
                sid = self.mcap.register_schema(topic.type, SCHEMA_ENCODING, message_definition(topic.type).encode())
                self.schemas[topic.type] = sid
            meta = {"offered_qos_profiles": qos_yaml(topic.qos), "topic_type_hash": topic.type_hash}
            cid = self.mcap.register_channel(topic.name, "cdr", sid, meta)
            self.channels[topic.name] = cid
        return cid

    def close(self, meta_text: str) -> None:
        self.mcap.add_metadata("rosbag2", {"serialized_metadata": meta_text})
        self.mcap.finish()
        self.stream.close()


class BagWriter:
    """Write a ROS 2 MCAP bag.

    ``path`` ending in ``.mcap`` writes that bare file (split parts: ``<stem>_0.mcap``, ...);
    any other path is a rosbag2 bag directory (created; must not exist or be empty) holding
    ``<name>_0.mcap``, ``<name>_1.mcap``, ... and ``metadata.yaml``.

    Args:
        path: the .mcap file or the bag directory.
        contract: topics known by contract key or name, registered on first write (default: none;
            then every topic needs :meth:`add_topic`).
        chunk_size: uncompressed bytes per chunk before it is closed.
        compression: ``zstd``, ``lz4`` or ``none``.
        flush_interval_s: close the open chunk and flush the file at least this often (wall time,
            checked on each write; call :meth:`flush` from a timer when writes may pause).
        split_size_bytes: start a new file once the current one reaches this size.
        split_duration_s: start a new file once its messages span this much log time.

    Raises:
        BagError: bad options, an existing non-empty bag directory, unknown topics or types.
    """

    def __init__(
        self,
        path: str | Path,
        contract: TopicContract | None = None,
        *,
        chunk_size: int = 1 << 20,
        compression: str = "zstd",
        flush_interval_s: float = 0.5,
        split_size_bytes: int | None = None,
        split_duration_s: float | None = None,
    ) -> None:
        self.path = Path(path)
        src = str(self.path)
        if compression not in _COMPRESSION:
            raise BagError("compression", compression, f"must be one of {', '.join(_COMPRESSION)}", src)
        if chunk_size < 1:
            raise BagError("chunk_size", chunk_size, "must be >= 1", src)
        if not flush_interval_s > 0:
            raise BagError("flush_interval_s", flush_interval_s, "must be > 0", src)
        if split_size_bytes is not None and split_size_bytes < 1024:
            raise BagError("split_size_bytes", split_size_bytes, "must be >= 1024 (rosbag2's minimum split size)", src)
        if split_duration_s is not None and not split_duration_s > 0:
            raise BagError("split_duration_s", split_duration_s, "must be > 0", src)
        self.contract = contract
        self._chunk_size, self._compression = chunk_size, _COMPRESSION[compression]
        self._flush_interval = flush_interval_s
        self._split_size = split_size_bytes
        self._split_ns = None if split_duration_s is None else int(split_duration_s * 1e9)
        self._split = split_size_bytes is not None or split_duration_s is not None
        self.is_directory = self.path.suffix != ".mcap"
        if self.is_directory:
            if self.path.exists() and (not self.path.is_dir() or any(self.path.iterdir())):
                raise BagError("path", src, "bag directory exists and is not empty", src)
            self.path.mkdir(parents=True, exist_ok=True)
        else:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        self._topics: dict[str, TopicStats] = {}
        self._done: list[FileStats] = []
        self._file: _File | None = None
        self._last_flush = time.monotonic()
        self._closed = False
        self._open_next()

    # -- files -------------------------------------------------------------------------------
    def _file_path(self, index: int) -> Path:
        if self.is_directory:
            return self.path / f"{self.path.name}_{index}.mcap"
        if self._split:
            return self.path.with_name(f"{self.path.stem}_{index}.mcap")
        return self.path

    def _open_next(self) -> None:
        self._file = _File(self._file_path(len(self._done)), self._chunk_size, self._compression)

    def _finish_file(self) -> None:
        f = self._file
        assert f is not None
        self._done.append(f.stats)
        meta = bag_metadata(list(self._topics.values()), self._done)
        f.close(dump(meta, wrap=False))
        self._file = None
        if self.is_directory:
            self._write_metadata_yaml()

    def _write_metadata_yaml(self) -> None:
        files = self._done + ([self._file.stats] if self._file is not None else [])
        tmp = self.path / "metadata.yaml.tmp"
        tmp.write_text(dump(bag_metadata(list(self._topics.values()), files), wrap=True), encoding="utf-8")
        tmp.replace(self.path / "metadata.yaml")

    @property
    def files(self) -> list[Path]:
        """The .mcap files written so far (the open one last)."""
        done = [self._file_path(i) for i in range(len(self._done))]
        return done + ([self._file.path] if self._file is not None else [])

    @property
    def counts(self) -> dict[str, int]:
        """Messages written per topic name."""
        return {t.name: t.count for t in self._topics.values()}

    # -- topics ------------------------------------------------------------------------------
    def add_topic(self, name: str, type: str, qos: QosSpec | None = None) -> None:  # noqa: A002
        """Declare a topic (a channel appears in each file on its first message).

        Raises:
            BagError: the name is already declared with another type, or the type is unknown.
        """
        old = self._topics.get(name)
        if old is not None:
            if old.type != type:
                raise BagError(f"topic {name}", type, f"already added with type {old.type}", str(self.path))
            return
        message_definition(type)  # fail now, not on the first message
        self._topics[name] = TopicStats(name, type, qos, type_hash(type))

    def _topic(self, topic: str) -> TopicStats:
        t = self._topics.get(topic)
        if t is not None:
            return t
        if self.contract is not None:
            spec = self.contract.by_name(topic) if topic.startswith("/") else self.contract.topic(topic)
            self.add_topic(spec.name, spec.type, spec.qos)
            return self._topics[spec.name]
        raise BagError("topic", topic, f"not added; added: {', '.join(self._topics) or 'none'}", str(self.path))

    # -- writing -----------------------------------------------------------------------------
    def write(self, topic: str, msg: Any, log_time_ns: int, publish_time_ns: int | None = None) -> None:
        """Serialise ``msg`` (a dict, an attribute object such as an rclpy message, or a rosbags
        message) as the topic's type and write it.

        Args:
            topic: ROS name (or contract key when a contract is given).
            msg: the message; missing fields take ROS zero defaults.
            log_time_ns: receive/log time, ns.
            publish_time_ns: publish time, ns (default ``log_time_ns``).

        Raises:
            BagError: unknown topic, a field not in the type, a value that does not fit.
        """
        t = self._topic(topic)
        self._write(t, serialize(t.type, msg), log_time_ns, publish_time_ns)

    def write_cdr(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int | None = None) -> None:
        """Write already serialised CDR bytes (e.g. from an rclpy raw subscription) unchanged."""
        self._write(self._topic(topic), data, log_time_ns, publish_time_ns)

    def write_block(self, topic: str, columns: list[str] | tuple[str, ...], data: NDArray[np.float64], log_time_ns: int) -> None:
        """Write a sample block (see ``blocks.py``) as std_msgs/msg/Float64MultiArray."""
        self.write(topic, encode_block(columns, data, source=topic), log_time_ns)

    def _write(self, t: TopicStats, data: bytes, log_ns: int, pub_ns: int | None) -> None:
        if self._closed:
            raise BagError("writer", str(self.path), "is closed", str(self.path))
        f = self._file
        assert f is not None
        if self._split and f.stats.count and (
            (self._split_size is not None and f.stream.tell() >= self._split_size)
            or (self._split_ns is not None and f.stats.start_ns is not None and log_ns - f.stats.start_ns >= self._split_ns)
        ):
            self._finish_file()
            self._open_next()
            f = self._file
            assert f is not None
        cid = f.channel(t)
        f.mcap.add_message(cid, log_ns, data, log_ns if pub_ns is None else pub_ns, f.stats.count)
        f.stats.add(t.name, log_ns)
        t.count += 1
        now = time.monotonic()
        if now - self._last_flush >= self._flush_interval:
            f.mcap.flush()
            self._last_flush = now

    def flush(self) -> None:
        """Close the open chunk and flush the file (what is flushed survives a killed process)."""
        if self._file is not None:
            self._file.mcap.flush()
        self._last_flush = time.monotonic()

    def close(self) -> None:
        """Write the summary of the open file and, for a directory, metadata.yaml."""
        if self._closed:
            return
        self._finish_file()
        self._closed = True

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        self.close()
