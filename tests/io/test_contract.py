"""Topic contract: the shipped topics.yaml loads; every bad entry is rejected naming the key."""
from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from ris_twin.io import BLOCK_TYPE, ContractError, QosSpec, load_contract
from ris_twin.paths import msg_config_dir


def _write(tmp_path: Path, doc: dict) -> Path:
    p = tmp_path / "topics.yaml"
    p.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
    return p


def _base() -> dict:
    return yaml.safe_load((msg_config_dir() / "topics.yaml").read_text(encoding="utf-8"))


def test_shipped_contract_loads() -> None:
    c = load_contract()
    t = c.topic("table_motion")
    assert t.name == "/ris/table/motion"
    assert t.type == BLOCK_TYPE
    assert t.columns == ("t", "d_x", "d_y", "a_x", "a_y")
    assert t.units is not None and len(t.units) == len(t.columns)
    assert t.qos == QosSpec("reliable", "volatile", 1000)  # 1 s of 1-ms blocks
    assert t.frame == "table"
    assert c.topic("platform_pose").child_frame == "platform"
    assert c.topic("twin_block").dynamic_columns
    assert c.topic("clock").qos.reliability == "best_effort"
    assert c.by_name("/ris/twin/alarms").key == "alarms"
    assert c.select(["table_motion", "/clock"]) == (t, c.topic("clock"))
    assert len({s.name for s in c}) == len(c) == len(c.keys)


def test_unknown_key_lists_known() -> None:
    c = load_contract()
    with pytest.raises(ContractError, match=r"topic = 'nope'.*known: table_motion, string_pots"):
        c.topic("nope")
    with pytest.raises(ContractError, match=r"topic name = '/x'.*/ris/table/motion"):
        c.by_name("/x")


@pytest.mark.parametrize(("edit", "match"), [
    (lambda d: d.update(extra=1), r"<root>\.extra = 1 .*unknown key"),
    (lambda d: d.update(version=2), r"version = 2 .*must be 1"),
    (lambda d: d["topics"]["table_motion"].update(colour="red"), r"topics\.table_motion\.colour = 'red'.*unknown key"),
    (lambda d: d["topics"]["table_motion"].update(qos="fast"), r"topics\.table_motion\.qos = 'fast'.*unknown profile; known: stream"),
    (lambda d: d["topics"]["table_motion"].update(name="ris/x"), r"topics\.table_motion\.name = 'ris/x'.*absolute ROS name"),
    (lambda d: d["topics"]["table_motion"].update(type="std_msgs/Float64MultiArray"), r"topics\.table_motion\.type.*pkg/msg/Type"),
    (lambda d: d["topics"]["test_info"].update(block=True), r"topics\.test_info\.type.*block topics must be"),
    (lambda d: d["topics"]["table_motion"].update(columns=["t", "a,b"]), r"topics\.table_motion\.columns = 'a,b'.*identifiers"),
    (lambda d: d["topics"]["table_motion"].update(columns=["t", "t"], units=["s", "s"]), r"topics\.table_motion\.columns.*unique"),
    (lambda d: d["topics"]["table_motion"].update(columns=["d_x", "t"], units=["m", "s"]), r"first column must be 't'"),
    (lambda d: d["topics"]["table_motion"].update(units=["s"]), r"topics\.table_motion\.units.*list of 5 strings"),
    (lambda d: d["topics"]["table_motion"].update(frame="moon"), r"topics\.table_motion\.frame = 'moon'.*unknown frame; known: world"),
    (lambda d: d["topics"]["table_motion"].update(rate_hz=-1), r"topics\.table_motion\.rate_hz = -1.*>= 0"),
    (lambda d: d["topics"]["table_motion"].pop("qos"), r"topics\.table_motion\.qos = None.*missing"),
    (lambda d: d["topics"]["clock"]["qos"].update(reliability="sometimes"), r"topics\.clock\.qos\.reliability = 'sometimes'.*reliable, best_effort"),
    (lambda d: d["qos_profiles"]["stream"].update(depth=0), r"qos_profiles\.stream\.depth = 0.*>= 1"),
    (lambda d: d["topics"]["clock"].update(name="/ris/table/motion"), r"topics\.clock\.name = '/ris/table/motion'.*already used by topics\.table_motion"),
    (lambda d: d["topics"]["test_info"].update(columns=["t"]), r"topics\.test_info\.columns.*only block topics"),
])
def test_bad_contract_rejected(tmp_path: Path, edit, match: str) -> None:
    d = _base()
    edit(d)
    p = _write(tmp_path, d)
    with pytest.raises(ContractError, match=match) as info:
        load_contract(p)
    assert str(p) in str(info.value)


def test_missing_and_bad_yaml(tmp_path: Path) -> None:
    with pytest.raises(ContractError, match=r"cannot read the topic contract"):
        load_contract(tmp_path / "none.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("topics: [\n", encoding="utf-8")
    with pytest.raises(ContractError, match=r"not valid YAML"):
        load_contract(bad)
