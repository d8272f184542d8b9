"""Writer -> reader roundtrip for every contract type; rosbags, rclpy and mcap-ros2 read our files."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from ris_twin.io import BagError, BagWriter, ContractError, decode_block, load_contract, open_bag
from ris_twin.io._msgdefs import message_definition

C = load_contract()
T0 = 1_700_000_000 * 10**9


def _sample(spec) -> dict:
    """A non-trivial message of each contract type."""
    if spec.block:
        cols = spec.columns or ("t", "u_x", "u_y")
        return {"layout": {"dim": [{"label": "sample", "size": 2, "stride": 2 * len(cols)}, {"label": ",".join(cols), "size": len(cols), "stride": len(cols)}], "data_offset": 0},
                "data": np.arange(2 * len(cols), dtype=float)}
    header = {"stamp": {"sec": 12, "nanosec": 34}, "frame_id": spec.frame or ""}
    return {
        "std_msgs/msg/String": {"data": '{"preset": "single"}'},
        "rosgraph_msgs/msg/Clock": {"clock": {"sec": 5, "nanosec": 6}},
        "sensor_msgs/msg/JointState": {"header": header, "name": ["u_x", "u_y"], "position": [0.1, -0.2], "velocity": [1.0, 2.0]},
        "geometry_msgs/msg/PoseStamped": {"header": header, "pose": {"position": {"x": 0.5}, "orientation": {"z": 0.1, "w": 0.99}}},
        "geometry_msgs/msg/PoseArray": {"header": header, "poses": [{"position": {"x": 1.0}}, {"position": {"y": 2.0}}]},
        "diagnostic_msgs/msg/DiagnosticArray": {"header": header, "status": [{"level": 1, "name": "impact_predicted", "values": [{"key": "margin", "value": "0.01"}]}]},
        "visualization_msgs/msg/MarkerArray": {"markers": [
            {"header": header, "ns": "bowls", "id": 3, "type": 3, "action": 0,
             "pose": {"position": {"x": 0.2}, "orientation": {"w": 1.0}}, "scale": {"x": 0.18, "y": 0.18, "z": 0.01},
             "color": {"r": 0.5, "g": 0.5, "b": 0.5, "a": 1.0}},
            {"header": header, "ns": "balls", "id": 0, "type": 7, "action": 0, "pose": {"orientation": {"w": 1.0}},
             "scale": {"x": 0.05, "y": 0.05, "z": 0.05}, "points": [{"x": 0.1, "y": 0.2, "z": 0.03}]}]},
    }[spec.type]


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("bags") / "all"
    with BagWriter(path, C) as w:
        for i, spec in enumerate(C):
            for j in range(3):
                w.write(spec.key, _sample(spec), T0 + i * 10**6 + j)
    return path


def test_roundtrip_every_type(bag: Path) -> None:
    with open_bag(bag) as r:
        topics = r.topics()
        assert {k: (v.type, v.count) for k, v in topics.items()} == {s.name: (s.type, 3) for s in C}
        msgs = {t: m for t, _, m in r.read()}
    assert msgs["/ris/test_info"].data == '{"preset": "single"}'
    assert msgs["/clock"].clock.sec == 5
    js = msgs["/ris/twin/state"]
    assert list(js.name) == ["u_x", "u_y"] and list(js.position) == [0.1, -0.2] and js.header.frame_id == "table"
    assert msgs["/ris/twin/pose"].pose.orientation.w == 0.99
    assert msgs["/ris/twin/balls"].poses[1].position.y == 2.0
    assert msgs["/ris/twin/alarms"].status[0].values[0].key == "margin"
    cols, a = decode_block(msgs["/ris/table/motion"])
    assert cols == C.topic("table_motion").columns
    np.testing.assert_array_equal(a, np.arange(10.0).reshape(2, 5))


def test_rosbag2_layout(bag: Path) -> None:
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    assert meta["relative_file_paths"] == ["all_0.mcap"] and meta["message_count"] == 3 * len(C)
    with (bag / "all_0.mcap").open("rb") as f:
        reader = make_reader(f)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert summary is not None and summary.statistics.message_count == 3 * len(C)
        for ch in summary.channels.values():
            spec = C.by_name(ch.topic)
            assert ch.message_encoding == "cdr"
            qos = yaml.safe_load(ch.metadata["offered_qos_profiles"])[0]
            assert (qos["reliability"], qos["durability"], qos["depth"]) == (spec.qos.reliability, spec.qos.durability, spec.qos.depth)
            assert ch.metadata["topic_type_hash"].startswith("RIHS01_")
            sch = summary.schemas[ch.schema_id]
            assert sch.encoding == "ros2msg" and sch.name == spec.type
            assert sch.data.decode() == message_definition(spec.type)
        # mcap-ros2-support decodes with our schema text (an independent parser of it)
        n = sum(1 for _ in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages())
        assert n == 3 * len(C)


def test_schema_text_follows_rosbag2() -> None:
    text = message_definition("geometry_msgs/msg/PoseStamped")
    sep = "\n" + "=" * 80 + "\nMSG: "
    assert [p.split("\n", 1)[0] for p in text.split(sep)[1:]] == [
        "geometry_msgs/Pose", "geometry_msgs/Point", "geometry_msgs/Quaternion", "std_msgs/Header", "builtin_interfaces/Time"]
    with pytest.raises(BagError, match=r"message type = 'nope_msgs/msg/X'.*unknown to rosbags"):
        message_definition("nope_msgs/msg/X")


def test_rosbags_reads_ours(bag: Path) -> None:
    for paths in ([bag], [bag / "all_0.mcap"]):
        with AnyReader(paths) as ar:
            assert {c.topic: c.msgcount for c in ar.connections} == {s.name: 3 for s in C}
            for con, _t, raw in ar.messages():
                m = ar.deserialize(raw, con.msgtype)
                if con.topic == "/ris/table/motion":
                    np.testing.assert_array_equal(decode_block(m)[1], np.arange(10.0).reshape(2, 5))


def test_rclpy_deserializes_ours(bag: Path) -> None:
    from rclpy.serialization import deserialize_message  # message decoding only, no node
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    with open_bag(bag) as r:
        raw = {t: d for t, _, d in r.read(raw=True)}
    js = deserialize_message(raw["/ris/twin/state"], JointState)
    assert list(js.position) == [0.1, -0.2]
    assert decode_block(deserialize_message(raw["/ris/table/motion"], Float64MultiArray))[1].shape == (2, 5)


def test_missing_topics_listed(bag: Path) -> None:
    with open_bag(bag) as r, pytest.raises(BagError, match=r"topics = \['/nope'\].*missing from the bag; present: /clock \(rosgraph_msgs/msg/Clock, 3\)"):
        list(r.read(["/ris/table/motion", "/nope"]))


def test_split_by_size_and_duration(tmp_path: Path) -> None:
    cols = C.topic("table_motion").columns
    rng = np.random.default_rng(0)
    with BagWriter(tmp_path / "s", C, split_size_bytes=20_000, chunk_size=4096) as w:
        for i in range(300):
            a = rng.normal(size=(16, 5))
            a[0, 0] = i
            w.write_block("table_motion", cols, a, T0 + i * 10**7)
    files = sorted((tmp_path / "s").glob("*.mcap"))
    assert len(files) >= 3 and (tmp_path / "s" / "s_0.mcap") in files
    with open_bag(tmp_path / "s") as r:
        _, a = r.read_blocks("/ris/table/motion")
    np.testing.assert_array_equal(a[::16, 0], np.arange(300.0))
    with AnyReader([tmp_path / "s"]) as ar:
        assert sum(1 for _ in ar.messages()) == 300
    with BagWriter(tmp_path / "d.mcap", C, split_duration_s=1.0) as w:
        for i in range(300):
            w.write_block("table_motion", cols, np.zeros((1, 5)), T0 + i * 10**7)  # 3 s of log time
    assert [p.name for p in w.files] == ["d_0.mcap", "d_1.mcap", "d_2.mcap"]
    assert sum(open_bag(p).topics()["/ris/table/motion"].count for p in w.files) == 300


def test_writer_rejects(tmp_path: Path) -> None:
    with pytest.raises(BagError, match=r"compression = 'bz2'.*zstd, lz4, none"):
        BagWriter(tmp_path / "a.mcap", compression="bz2")
    with pytest.raises(BagError, match=r"split_size_bytes = 10 .*>= 1024"):
        BagWriter(tmp_path / "a.mcap", split_size_bytes=10)
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("x")
    with pytest.raises(BagError, match=r"exists and is not empty"):
        BagWriter(tmp_path / "full")
    with BagWriter(tmp_path / "b.mcap") as w:
        with pytest.raises(BagError, match=r"topic = '/x'.*not added; added: none"):
            w.write("/x", {}, 0)
        w.add_topic("/x", "std_msgs/msg/String")
        with pytest.raises(BagError, match=r"topic /x = 'std_msgs/msg/Bool'.*already added with type std_msgs/msg/String"):
            w.add_topic("/x", "std_msgs/msg/Bool")
        with pytest.raises(BagError, match=r"std_msgs/msg/String\.colour = 1.*not a field"):
            w.write("/x", {"colour": 1}, 0)
    with BagWriter(tmp_path / "c.mcap", C) as w, pytest.raises(ContractError, match=r"topic = 'nope'.*known"):
        w.write("nope", {}, 0)
    with pytest.raises(BagError, match=r"is closed"):
        w.write("test_info", {}, 0)
