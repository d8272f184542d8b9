"""rosbag2 conventions for MCAP: QoS YAML, channel metadata, the ``rosbag2`` metadata record, metadata.yaml.

Follows ros2/rosbag2 (Jazzy): ``rosbag2_storage/src/rosbag2_storage/qos.cpp`` (QoS as a YAML list,
version 9 string enums, infinite durations as {sec: 9223372036, nsec: 854775807}),
``rosbag2_storage_mcap/src/mcap_storage.cpp`` (channel metadata ``offered_qos_profiles`` and
``topic_type_hash``; a Metadata record ``rosbag2`` holding ``serialized_metadata``) and
``rosbag2_storage/src/rosbag2_storage/metadata_io.cpp`` (``metadata.yaml``, version 9).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import yaml

if TYPE_CHECKING:
    from ris_twin.io.contract import QosSpec

__all__ = ["ROSBAG2_VERSION", "FileStats", "TopicStats", "bag_metadata", "qos_yaml"]

ROSBAG2_VERSION = 9
_INFINITE = {"sec": 9223372036, "nsec": 854775807}


def qos_profile(qos: QosSpec | None) -> dict[str, Any]:
    """One offered QoS profile as rosbag2 (version 9) serialises it."""
    return {
        "history": "keep_last",
        "depth": qos.depth if qos else 10,
        "reliability": qos.reliability if qos else "reliable",
        "durability": qos.durability if qos else "volatile",
        "deadline": dict(_INFINITE),
        "lifespan": dict(_INFINITE),
        "liveliness": "automatic",
        "liveliness_lease_duration": dict(_INFINITE),
        "avoid_ros_namespace_conventions": False,
    }


def qos_from_yaml(text: str) -> QosSpec | None:
    """The first offered profile of channel metadata ``offered_qos_profiles`` (None if unreadable)."""
    from ris_twin.io.contract import QosSpec  # noqa: PLC0415 - contract imports nothing of this module

    try:
        p = yaml.safe_load(text)[0]
        return QosSpec(str(p["reliability"]), str(p["durability"]), int(p["depth"]))
    except Exception:  # noqa: BLE001 - foreign or older metadata: fall back to the default profile
        return None


def qos_yaml(qos: QosSpec | None) -> str:
    """The channel metadata value ``offered_qos_profiles``: a YAML list with one profile."""
    return yaml.safe_dump([qos_profile(qos)], sort_keys=False, default_flow_style=False)


@dataclass(slots=True)
class TopicStats:
    """Per-topic bookkeeping for metadata.yaml."""

    name: str
    type: str
    qos: QosSpec | None
    type_hash: str
    count: int = 0


@dataclass(slots=True)
class FileStats:
    """Per-file bookkeeping for metadata.yaml."""

    path: str
    start_ns: int | None = None
    end_ns: int | None = None
    count: int = 0
    topics: dict[str, int] = field(default_factory=dict)

    def add(self, topic: str, t_ns: int) -> None:
        self.count += 1
        self.topics[topic] = self.topics.get(topic, 0) + 1
        self.start_ns = t_ns if self.start_ns is None else min(self.start_ns, t_ns)
        self.end_ns = t_ns if self.end_ns is None else max(self.end_ns, t_ns)


def bag_metadata(topics: list[TopicStats], files: list[FileStats]) -> dict[str, Any]:
    """The ``rosbag2_bagfile_information`` mapping (metadata.yaml, version 9, storage ``mcap``)."""
    starts = [f.start_ns for f in files if f.start_ns is not None]
    ends = [f.end_ns for f in files if f.end_ns is not None]
    start = min(starts) if starts else 0
    duration = (max(ends) - start) if ends else 0
    return {
        "version": ROSBAG2_VERSION,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": sum(f.count for f in files),
        "topics_with_message_count": [
            {
                "topic_metadata": {
                    "name": t.name,
                    "type": t.type,
                    "serialization_format": "cdr",
                    "offered_qos_profiles": [qos_profile(t.qos)],
                    "type_description_hash": t.type_hash,
                },
                "message_count": t.count,
            }
            for t in topics
        ],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [f.path for f in files],
        "files": [
            {
                "path": f.path,
                "starting_time": {"nanoseconds_since_epoch": f.start_ns or 0},
                "duration": {"nanoseconds": (f.end_ns - f.start_ns) if f.start_ns is not None and f.end_ns is not None else 0},
                "message_count": f.count,
            }
            for f in files
        ],
        "custom_data": None,
        "ros_distro": "jazzy",
    }


def dump(meta: dict[str, Any], *, wrap: bool) -> str:
    """YAML text of ``meta``; ``wrap`` puts it under ``rosbag2_bagfile_information`` (metadata.yaml)."""
    doc = {"rosbag2_bagfile_information": meta} if wrap else meta
    return yaml.safe_dump(doc, sort_keys=False, default_flow_style=False)
