"""A recorded run, read from a bag in ONE pass: the test, the DAQ streams, the twin's samples, alarms.

Every topic is read in the same linear walk over the file (a walk per topic would decompress the
file once per topic). Sample blocks are kept as their numpy parts and concatenated once per topic,
so memory is about the size of the data (plus one copy during the concatenation); the 50 Hz
poses are copied into arrays as they come; of the alarms only the transitions are kept.
A truncated or damaged bag yields what is readable, with the reader's message in ``warnings``.
"""
from __future__ import annotations

import json
import logging
import math
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from rosbags.typesys import Stores, get_typestore

from ris_twin.errors import RisTwinError
from ris_twin.io import BagError, decode_block, load_contract, open_bag
from ris_twin.model import load_preset
from ris_twin.model.params import params_from_dict
from ris_twin.viz.errors import MissingTopicsError, VizError

if TYPE_CHECKING:
    from numpy.typing import NDArray

    from ris_twin.model import PlatformParams

__all__ = ["Alarm", "Block", "RunData", "load_run"]

log = logging.getLogger(__name__)

_BLOCK_KEYS = ("table_motion", "string_pots", "platform_accel", "twin_block")
_POSE_KEYS = ("measured_pose",)
LEVELS = ("OK", "WARN", "ERROR", "STALE")


@dataclass(frozen=True, slots=True)
class Block:
    """All samples of one block topic: ``columns`` (c,) and ``data`` (k, c); ``col(name)`` is a column."""

    columns: tuple[str, ...]
    data: NDArray[np.float64]

    def col(self, name: str) -> NDArray[np.float64]:
        """One column (a view), by name.

        Raises:
            VizError: no such column.
        """
        try:
            return self.data[:, self.columns.index(name)]
        except ValueError:
            raise VizError("column", name, f"not in the block's columns {list(self.columns)}") from None

    def __len__(self) -> int:
        return int(self.data.shape[0])


@dataclass(frozen=True, slots=True)
class Alarm:
    """One alarm transition of /ris/twin/alarms: a kind whose level or message changed."""

    t: float
    kind: str
    level: int
    message: str

    @property
    def level_name(self) -> str:
        """OK / WARN / ERROR / STALE."""
        return LEVELS[self.level] if 0 <= self.level < len(LEVELS) else str(self.level)


@dataclass(frozen=True, slots=True)
class RunData:
    """What a bag holds about one test (see the module docstring).

    Attributes:
        path: the bag.
        topics: name -> ROS type of every topic read.
        info: the /ris/test_info JSON (None without it or when unparseable).
        params: the platform (test_info, else the ``single`` preset).
        direction_deg: loading direction (test_info, else 90).
        rate_hz: the DAQ rate (test_info, else from the table stamps).
        motion: the motion name of test_info ("" if unknown).
        blocks: contract key (table_motion, string_pots, platform_accel, twin_block) -> Block.
        poses: contract key (measured_pose) -> (k, 4) [t, u_x, u_y, theta].
        alarms: transitions, in bag order.
        warnings: what went wrong while reading (a truncated file, a bad message).
    """

    path: Path
    topics: dict[str, str]
    info: dict[str, Any] | None
    params: PlatformParams
    direction_deg: float
    rate_hz: float
    motion: str
    blocks: dict[str, Block]
    poses: dict[str, NDArray[np.float64]]
    alarms: tuple[Alarm, ...] = ()
    warnings: tuple[str, ...] = field(default=())

    @property
    def table(self) -> Block:
        """The /ris/table/motion samples (always present)."""
        return self.blocks["table_motion"]

    @property
    def twin(self) -> Block | None:
        """The /ris/twin/block samples, or None."""
        return self.blocks.get("twin_block")

    @property
    def axes(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(e_L, e_T): longitudinal (the loading direction) and transverse unit vectors, table axes."""
        phi = math.radians(self.direction_deg)
        e_l = np.array([math.sin(phi), math.cos(phi)])
        return e_l, np.array([-e_l[1], e_l[0]])

    @property
    def is_pulse(self) -> bool:
        """A pulse test (test_info's motion name starts with ``pulse``)."""
        return self.motion.lower().startswith("pulse")


def _quat_yaw(z: float, w: float) -> float:
    return 2.0 * math.atan2(z, w)


def _level(raw: Any) -> int:
    if isinstance(raw, (bytes, bytearray)):
        return int(raw[0]) if raw else 0
    return int(raw)


def _parse_info(text: str, source: str) -> tuple[dict[str, Any] | None, list[str]]:
    try:
        doc = json.loads(text)
    except ValueError as exc:
        return None, [f"{source} /ris/test_info is not JSON ({exc}); using the single preset"]
    return (doc if isinstance(doc, dict) else None), []


def _alarm_transitions(msg: Any, last: dict[str, tuple[int, str]], alarms: list[Alarm]) -> None:
    """Append the kinds of a DiagnosticArray whose level or (non-OK) message changed."""
    for s in msg.status:
        kind = s.name.rsplit("/", 1)[-1]
        lv = _level(s.level)
        if last.get(kind, (0, "OK"))[0] == lv and (lv == 0 or last[kind][1] == s.message):
            continue
        last[kind] = (lv, s.message)
        kv = {v.key: v.value for v in s.values}
        try:
            t = float(kv.get("stamp") or "nan")
        except ValueError:
            t = math.nan
        if not math.isfinite(t):
            t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        alarms.append(Alarm(t, kind, lv, s.message))


def _block_shape(raw: bytes) -> tuple[int, int] | None:
    """(k, c) of a Float64MultiArray block from its CDR bytes, without decoding it; None if malformed.

    CDR (little or big endian by the encapsulation header): layout.dim is a sequence of
    (string label, uint32 size, uint32 stride); strings are uint32 length (with the NUL) + bytes,
    and every uint32 is 4-aligned relative to the end of the 4-byte header.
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
        return sizes[0], sizes[1]
    except struct.error:
        return None


def _count_rows(reader: Any, names: dict[str, str]) -> dict[str, tuple[int, int]]:
    """First walk: rows and columns of every block topic (so the second walk fills preallocated arrays:
    a long log then needs about the memory of its samples, not a list of parts plus their concatenation)."""
    rows: dict[str, list[int]] = {}
    try:
        for topic, _ns, raw in reader.read(topics=list(names), raw=True):
            shape = _block_shape(raw)
            if shape is not None:
                r = rows.setdefault(names[topic], [0, shape[1]])
                r[0] += shape[0]
    except BagError:
        pass  # the second walk reports it
    return {k: (v[0], v[1]) for k, v in rows.items()}


def load_run(path: str | Path, *, purpose: str = "ris-twin view", need: tuple[str, ...] = ("table_motion",)) -> RunData:
    """Read a bag into a :class:`RunData` in one pass.

    Args:
        path: a .mcap file or a rosbag2 bag directory.
        purpose: named in the missing-topic error.
        need: contract keys that must be present (their topic names are listed when missing).

    Returns:
        The run; a truncated bag gives the samples up to the cut and a warning.

    Raises:
        MissingTopicsError: a needed topic is absent (the message lists what the bag holds).
        VizError: no such bag, or an unusable test_info.
    """
    c = load_contract()
    names = {c.topic(k).name: k for k in (*_BLOCK_KEYS, *_POSE_KEYS, "test_info", "alarms")}
    src = str(path)
    parts: dict[str, list[NDArray[np.float64]]] = {}
    cols: dict[str, tuple[str, ...]] = {}
    poses: dict[str, list[tuple[float, float, float, float]]] = {}
    alarms: list[Alarm] = []
    last: dict[str, tuple[int, str]] = {}
    warnings: list[str] = []
    info_text: str | None = None
    try:
        reader = open_bag(path, strict=True)
    except BagError as exc:
        raise VizError("bag", src, str(exc), src) from None
    ts = get_typestore(Stores.ROS2_JAZZY)
    types = {name: c.topic(k).type for name, k in names.items()}
    shapes = _count_rows(reader, {c.topic(k).name: k for k in _BLOCK_KEYS})
    buffers = {k: np.empty(shape) for k, shape in shapes.items()}
    filled = dict.fromkeys(buffers, 0)
    prev_alarm = b""
    try:
        for topic, _ns, raw in reader.read(raw=True):  # decode only the topics used (one walk)
            key = names.get(topic)
            if key is None:
                continue
            if key == "alarms":  # the full status at 50 Hz: decode only when it changed (after the stamp)
                if raw[12:] == prev_alarm:
                    continue
                prev_alarm = raw[12:]
            try:
                msg = ts.deserialize_cdr(raw, types[topic])
            except Exception as exc:  # noqa: BLE001 - any decoder failure names the message
                warnings.append(f"{topic}: undecodable message skipped ({exc})")
                continue
            if key in _BLOCK_KEYS:
                cc, a = decode_block(msg, source=f"{src} {topic}")
                if key not in cols:
                    cols[key] = cc
                elif cc != cols[key]:
                    warnings.append(f"{topic}: a block with columns {list(cc)} differs from {list(cols[key])}; skipped")
                    continue
                at = filled.get(key, 0)
                buf = buffers.get(key)
                if buf is None or buf.shape[1] != a.shape[1] or at + a.shape[0] > buf.shape[0]:
                    parts.setdefault(key, []).append(a)  # not foreseen by the first walk (cannot happen)
                else:
                    buf[at:at + a.shape[0]] = a
                    filled[key] = at + a.shape[0]
            elif key in _POSE_KEYS:
                st, p = msg.header.stamp, msg.pose
                poses.setdefault(key, []).append((st.sec + st.nanosec * 1e-9, p.position.x, p.position.y,
                                                  _quat_yaw(p.orientation.z, p.orientation.w)))
            elif key == "test_info":
                info_text = msg.data
            else:
                _alarm_transitions(msg, last, alarms)
    except BagError as exc:
        warnings.append(f"bag read stopped early: {exc}")
        log.warning("%s: %s", src, exc)
    except RisTwinError as exc:
        warnings.append(f"bad message: {exc}")
        log.warning("%s: %s", src, exc)
    topics = {ch.topic: (sc.schemas[ch.schema_id].name if ch.schema_id in sc.schemas else "")
              for sc in reader.scans.values() for ch in sc.channels.values()}  # no second walk
    for k, buf in buffers.items():  # the preallocated rows first, then anything unforeseen
        if filled[k] or k in parts:
            parts[k] = [buf[:filled[k]], *parts.get(k, [])]
    missing = [c.topic(k).name for k in need if k not in parts or not sum(len(x) for x in parts[k])]
    if missing:
        raise MissingTopicsError(missing, topics, src, purpose)
    blocks = {k: Block(cols[k], v[0] if len(v) == 1 else np.concatenate(v, axis=0)) for k, v in parts.items() if v}
    for v in parts.values():
        v.clear()
    info, w = _parse_info(info_text, src) if info_text is not None else (None, [f"{src}: no /ris/test_info; "
                                                                            "assuming the single preset, 90 deg"])
    warnings += w
    try:
        params = params_from_dict(info["platform"], source=f"{src} /ris/test_info") if info and "platform" in info \
            else load_preset("single")
    except RisTwinError as exc:
        raise VizError("/ris/test_info platform", info.get("platform") if info else None, str(exc), src) from None
    t = blocks["table_motion"].data[:, 0] if "table_motion" in blocks else np.zeros(0)
    rate = float(info.get("sample_rate_hz", 0.0)) if info else 0.0
    if not rate > 0 and t.size > 1 and (dt := float(np.median(np.diff(t)))) > 0:
        rate = 1.0 / dt
    return RunData(Path(path), topics, info, params, float(info.get("direction_deg", 90.0)) if info else 90.0,
                   rate, str(info.get("motion", "")) if info else "", blocks,
                   {k: np.asarray(v, dtype=np.float64).reshape(-1, 4) for k, v in poses.items()},
                   tuple(alarms), tuple(warnings))


def measured_pose_of(run: RunData, stride: int = 1, *, prefer_topic: bool = False
                     ) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
    """The measured platform pose: from the string pots (every ``stride``-th sample, exact inverse of
    the string geometry, :func:`ris_twin.sensors.measured_pose`) when the bag has them, else the
    recorded /ris/measured/pose; None without either. ``prefer_topic`` takes the recorded topic
    (50 Hz, no solving) first when it exists.

    Returns:
        ``(t (k,), pose (k, 3) [u_x, u_y, theta])`` (s; m, m, rad), table axes.
    """
    from ris_twin.sensors import SensorError, measured_pose
    from ris_twin.twin import default_layout

    mp = run.poses.get("measured_pose")
    if prefer_topic and mp is not None and len(mp):
        return mp[:, 0], mp[:, 1:4]
    sp = run.blocks.get("string_pots")
    if sp is not None and len(sp):
        tm = run.table
        t = sp.data[::stride, 0]
        e_l, _ = run.axes
        d = np.column_stack([np.interp(t, tm.data[:, 0], tm.col("d_x")), np.interp(t, tm.data[:, 0], tm.col("d_y"))])
        try:
            u, th = measured_pose(default_layout(run.params, run.direction_deg), sp.data[::stride, 1:4], d @ e_l)
            return t, np.column_stack([u, th])
        except SensorError as exc:
            log.warning("%s: measured pose from the string pots failed (%s); using /ris/measured/pose", run.path, exc)
    if mp is not None and len(mp):
        return mp[::stride, 0], mp[::stride, 1:4]
    return None
