"""CDR (de)serialisation of plain Python/numpy data through rosbags' ROS 2 Jazzy typestore (no rclpy)."""
from __future__ import annotations

import functools
from collections.abc import Mapping
from typing import Any

import numpy as np
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Typestore

from ris_twin.io.errors import BagError

__all__ = ["from_plain", "serialize", "type_hash", "typestore"]

_BASE, _NAME, _ARRAY, _SEQUENCE = 1, 2, 3, 4
_DTYPES = {
    "bool": np.bool_, "byte": np.uint8, "char": np.uint8, "int8": np.int8, "uint8": np.uint8,
    "int16": np.int16, "uint16": np.uint16, "int32": np.int32, "uint32": np.uint32,
    "int64": np.int64, "uint64": np.uint64, "float32": np.float32, "float64": np.float64,
}
_DEFAULTS = {"bool": False, "string": "", "wstring": "", "float32": 0.0, "float64": 0.0}


@functools.cache
def typestore() -> Typestore:
    """rosbags' typestore for ROS 2 Jazzy (all common_interfaces types)."""
    return get_typestore(Stores.ROS2_JAZZY)


def _get(obj: Any, name: str, where: str) -> Any:
    if isinstance(obj, Mapping):
        return obj.get(name)
    return getattr(obj, name, None)


def _value(desc: tuple[Any, Any], val: Any, where: str) -> Any:
    kind, arg = desc
    if kind == _BASE:
        typ = arg[0]
        if val is None:
            return _DEFAULTS.get(typ, 0)
        if typ in ("string", "wstring"):
            return str(val)
        if typ == "bool":
            return bool(val)
        if isinstance(val, (bytes, bytearray)) and len(val) == 1:  # rclpy's byte fields
            return val[0]
        return float(val) if typ.startswith("float") else int(val)
    if kind == _NAME:
        return from_plain(arg, {} if val is None else val, where)
    (sub, _n) = arg
    items = [] if val is None else val
    if sub[0] == _BASE and sub[1][0] in _DTYPES:
        return np.ascontiguousarray(np.asarray(items, dtype=_DTYPES[sub[1][0]]).reshape(-1))
    return [_value(sub, x, f"{where}[{i}]") for i, x in enumerate(items)]


def from_plain(msgtype: str, data: Any, where: str = "") -> Any:
    """A rosbags message object of ``msgtype`` from a dict / attribute object / rosbags message.

    Missing fields take ROS defaults (0, '', empty); numeric arrays become numpy arrays.

    Raises:
        BagError: unknown type or unknown field (named by its dotted path).
    """
    ts = typestore()
    cls = ts.types.get(msgtype)
    if cls is None:
        raise BagError("message type", msgtype, "unknown to the ROS 2 Jazzy typestore")
    if isinstance(data, cls):
        return data
    _consts, fields = ts.fielddefs[msgtype]
    names = {f for f, _ in fields}
    if isinstance(data, Mapping):
        extra = sorted(set(data) - names)
        if extra:
            raise BagError(f"{where or msgtype}.{extra[0]}", data[extra[0]], f"not a field of {msgtype}; fields: {', '.join(sorted(names))}")
    kwargs = {f: _value(desc, _get(data, f, where), f"{where or msgtype}.{f}") for f, desc in fields}
    return cls(**kwargs)


def serialize(msgtype: str, data: Any) -> bytes:
    """CDR bytes (little endian, with the 4-byte encapsulation header) of ``data`` as ``msgtype``."""
    try:
        return bytes(typestore().serialize_cdr(from_plain(msgtype, data), msgtype))
    except BagError:
        raise
    except (TypeError, ValueError, OverflowError) as exc:
        raise BagError("message", msgtype, f"cannot be serialised: {exc}") from None


@functools.cache
def type_hash(msgtype: str) -> str:
    """The RIHS01 type description hash (rosbag2 stores it as channel metadata ``topic_type_hash``)."""
    try:
        return typestore().hash_rihs01(msgtype)
    except KeyError:
        return ""
