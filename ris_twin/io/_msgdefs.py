"""ROS 2 message definitions as MCAP schema text, concatenated the way rosbag2 does it.

rosbag2's MCAP storage plugin (ros2/rosbag2, ``rosbag2_storage_mcap/src/message_definition_cache.cpp``)
stores, per type, the type's own ``.msg`` file followed by each dependency not yet seen, depth first in
sorted order, each introduced by a line of 80 ``=`` and ``MSG: pkg/Type``; schema encoding ``ros2msg``.
The ``.msg`` files come from ``<prefix>/share/<pkg>/msg/`` of the installed ROS packages (the PyPI
wheels of this venv ship them; so does /opt/ros/jazzy); if none is found the equivalent text generated
by rosbags' typestore (ROS 2 Jazzy) is used.
"""
from __future__ import annotations

import functools
import os
import re
import sys
from pathlib import Path

from rosbags.typesys import TypesysError

from ris_twin.io._typestore import typestore
from ris_twin.io.errors import BagError

__all__ = ["SCHEMA_ENCODING", "message_definition"]

SCHEMA_ENCODING = "ros2msg"
_SEPARATOR = "=" * 80 + "\n"
_TYPENAME_RE = re.compile(r"^([a-zA-Z][a-zA-Z0-9_]*)/((?:msg|srv)/)?([a-zA-Z][a-zA-Z0-9_]*)$")
_FIELD_TYPE_RE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_PRIMITIVES = frozenset(
    ("bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64", "string"),
)


def _share_roots() -> list[Path]:
    roots = [Path(p) / "share" for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    roots.append(Path(sys.prefix) / "share")
    return roots


@functools.cache
def _msg_file_text(name: str) -> str | None:
    m = _TYPENAME_RE.match(name)
    if m is None:
        raise BagError("message type", name, "not a ROS type name pkg/msg/Type")
    pkg, ns, typ = m.group(1), (m.group(2) or "msg/").rstrip("/"), m.group(3)
    for root in _share_roots():
        f = root / pkg / ns / f"{typ}.msg"
        if f.is_file():
            return f.read_text(encoding="utf-8")
    return None


def _deps(text: str, pkg: str) -> list[str]:
    out = set()
    for m in _FIELD_TYPE_RE.finditer(text):
        t = m.group(1)
        if t in _PRIMITIVES:
            continue
        out.add(t if "/" in t else f"{pkg}/{t}")
    return sorted(out)


@functools.cache
def message_definition(msgtype: str) -> str:
    """The full ``ros2msg`` schema text of ``msgtype`` (``pkg/msg/Type``), as rosbag2 writes it.

    Raises:
        BagError: the type is neither installed (``share/<pkg>/msg``) nor known to rosbags.
    """
    if _msg_file_text(msgtype) is None:
        try:
            return typestore().generate_msgdef(msgtype, ros_version=2)[0]
        except (KeyError, TypesysError):
            raise BagError("message type", msgtype, "no .msg definition installed and unknown to rosbags") from None
    seen: set[str] = set()

    def append(name: str, depth: int) -> str:
        if depth <= 0:
            raise BagError("message type", msgtype, "message definitions nest deeper than 50 levels")
        text = _msg_file_text(name)
        if text is None:
            raise BagError("message type", name, f"dependency of {msgtype} has no installed .msg definition")
        result = text
        for dep in _deps(text, name.split("/", 1)[0]):
            if dep not in seen:
                seen.add(dep)
                result += "\n" + _SEPARATOR + f"MSG: {dep}\n" + append(dep, depth - 1)
        return result

    return append(msgtype, 50)
