"""Recover a bag cut short (a writer killed before writing its footer and summary).

Every complete record is kept: the walk of ``_scan.py`` reads chunks front to back and stops at
the first one cut short; the schemas, channels (with their rosbag2 metadata), ``rosbag2`` metadata
records and messages read so far are written to a new, fully indexed MCAP file (and, for a bag
directory, a new metadata.yaml). A writer flushing every 0.5 s loses at most the last 0.5 s plus
the chunk being written when it died.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from mcap.writer import CompressionType
from mcap.writer import Writer as _McapWriter

from ris_twin.io._rosbag2 import FileStats, TopicStats, bag_metadata, dump, qos_from_yaml
from ris_twin.io._scan import Scan, scan
from ris_twin.io.errors import BagError, NotMcapError
from ris_twin.io.mcap_reader import bag_files, check_mcap
from ris_twin.io.mcap_writer import LIBRARY

__all__ = ["RecoverReport", "recover_bag"]


@dataclass(frozen=True, slots=True)
class RecoverReport:
    """What :func:`recover_bag` kept and lost.

    Attributes:
        src: the damaged bag (file or directory).
        dst: the recovered bag written.
        messages: messages recovered, all topics.
        per_topic: messages recovered per topic name.
        start_ns: first recovered log time (None when nothing was recovered).
        end_ns: last recovered log time.
        lost_bytes: bytes of the source after the last complete record.
        lost_span_ns: log-time span of the chunk cut short (from its header), when readable; the
            messages the writer still held in memory when killed are not in the file at all.
        problems: what stopped or was skipped, with file and offset.
        was_complete: every source file already had a footer (nothing to recover).
    """

    src: Path
    dst: Path
    messages: int
    per_topic: dict[str, int] = field(default_factory=dict)
    start_ns: int | None = None
    end_ns: int | None = None
    lost_bytes: int = 0
    lost_span_ns: tuple[int, int] | None = None
    problems: tuple[str, ...] = ()
    was_complete: bool = False

    def summary(self) -> str:
        """One paragraph for the CLI."""
        span = "" if self.start_ns is None or self.end_ns is None else f" spanning {(self.end_ns - self.start_ns) / 1e9:.3f} s"
        lost = "" if self.lost_span_ns is None else f"; chunk cut short covered {(self.lost_span_ns[1] - self.lost_span_ns[0]) / 1e9:.3f} s"
        state = "source was complete" if self.was_complete else f"{self.lost_bytes} bytes unreadable{lost}"
        return f"recovered {self.messages} messages{span} into {self.dst} ({state})"


def _default_dst(src: Path) -> Path:
    if src.suffix == ".mcap":
        return src.with_name(f"{src.stem}.recovered.mcap")
    return src.with_name(f"{src.name}_recovered")


def _recover_file(src: Path, dst: Path, compression: CompressionType) -> tuple[Scan, FileStats, dict[str, TopicStats]]:
    result = Scan()
    stats = FileStats(dst.name)
    topics: dict[str, TopicStats] = {}
    with dst.open("wb") as out:
        w = _McapWriter(out, compression=compression)
        w.start(profile="ros2", library=LIBRARY)
        sids: dict[int, int] = {}
        cids: dict[int, int] = {}
        for _off, m in scan(src, result):
            ch = result.channels.get(m.channel_id)
            if ch is None:
                continue
            if ch.id not in cids:
                sch = result.schemas.get(ch.schema_id)
                if sch is not None and sch.id not in sids:
                    sids[sch.id] = w.register_schema(sch.name, sch.encoding, sch.data)
                cids[ch.id] = w.register_channel(ch.topic, ch.message_encoding, sids.get(ch.schema_id, 0), dict(ch.metadata))
                topics[ch.topic] = TopicStats(ch.topic, sch.name if sch else "", qos_from_yaml(ch.metadata.get("offered_qos_profiles", "")), ch.metadata.get("topic_type_hash", ""))
            w.add_message(cids[ch.id], m.log_time, m.data, m.publish_time, m.sequence)
            stats.add(ch.topic, m.log_time)
            topics[ch.topic].count += 1
        w.add_metadata("rosbag2", {"serialized_metadata": dump(bag_metadata(list(topics.values()), [stats]), wrap=False)})
        w.finish()
    return result, stats, topics


def recover_bag(src: str | Path, dst: str | Path | None = None, *, compression: str = "zstd") -> RecoverReport:
    """Rewrite every readable message of a damaged bag into a valid, indexed bag.

    Args:
        src: a .mcap file, or a bag directory (each of its .mcap files is recovered).
        dst: where to write (default ``<stem>.recovered.mcap`` / ``<dir>_recovered``); a
            directory for a directory source; must not exist.
        compression: ``zstd``, ``lz4`` or ``none`` for the rewritten chunks.

    Returns:
        The report (messages recovered, per topic, time span kept, bytes and span lost).

    Raises:
        BagError: no such source, destination exists, or nothing at all is readable.
        NotMcapError: a source file that is not MCAP (empty, or no MCAP magic); nothing is written.
    """
    s = Path(src)
    files = bag_files(s)
    for f in files:  # before anything is written: a file that is not MCAP has nothing to recover
        try:
            check_mcap(f)
        except NotMcapError as exc:
            raise NotMcapError(str(f), exc.size, recovering=True) from None
    d = Path(dst) if dst is not None else _default_dst(s)
    if d.exists():
        raise BagError("dst", str(d), "already exists; choose another destination", str(s))
    comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}.get(compression)
    if comp is None:
        raise BagError("compression", compression, "must be one of zstd, lz4, none", str(s))
    directory = s.is_dir()
    if directory:
        d.mkdir(parents=True)
    else:
        d.parent.mkdir(parents=True, exist_ok=True)
    all_stats: list[FileStats] = []
    all_topics: dict[str, TopicStats] = {}
    problems: list[str] = []
    lost_bytes, lost_span, complete = 0, None, True
    for i, f in enumerate(files):
        out = d / f"{d.name}_{i}.mcap" if directory else d
        result, stats, topics = _recover_file(f, out, comp)
        if result.header is None and not result.channels:
            out.unlink(missing_ok=True)
            what = result.problems[0].what if result.problems else "no records"
            raise BagError("offset", 0, f"nothing recoverable: {what}", str(f))
        all_stats.append(stats)
        for name, t in topics.items():
            all_topics.setdefault(name, TopicStats(name, t.type, t.qos, t.type_hash)).count += t.count
        problems += [f"{f} offset {p.offset}: {p.what}" for p in result.problems]
        complete = complete and result.complete
        lost_bytes += max(0, result.size - result.end_offset) if not result.complete else 0
        lost_span = result.partial_chunk or lost_span
    if directory:
        (d / "metadata.yaml").write_text(dump(bag_metadata(list(all_topics.values()), all_stats), wrap=True), encoding="utf-8")
    starts = [x.start_ns for x in all_stats if x.start_ns is not None]
    ends = [x.end_ns for x in all_stats if x.end_ns is not None]
    return RecoverReport(
        src=s, dst=d, messages=sum(x.count for x in all_stats), per_topic={k: v.count for k, v in all_topics.items()},
        start_ns=min(starts) if starts else None, end_ns=max(ends) if ends else None, lost_bytes=lost_bytes,
        lost_span_ns=lost_span, problems=tuple(problems), was_complete=complete,
    )
