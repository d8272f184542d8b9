"""ris_twin.io.dds: the Fast DDS profile of each transport mode, its environment, refused modes."""
from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from ris_twin.io.dds import PROFILE_ENV, DdsModeError, parse_mode, profile_xml, transport_env
from ris_twin.paths import msg_config_dir

NS = {"p": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
HERE = "192.0.2.77"  # stands for a LAN address of this host (the interface check is patched)


@pytest.fixture
def lan(monkeypatch: pytest.MonkeyPatch) -> str:
    monkeypatch.setattr("ris_twin.io.dds._is_local", lambda addr: addr == HERE)
    return HERE


def _parse(text: str) -> ET.Element:
    return ET.fromstring(text.encode("utf-8"))


def _allowlist(root: ET.Element) -> list[str]:
    return [e.get("name", "") for e in root.findall(".//p:transport_descriptor/p:interfaces/p:allowlist/p:interface", NS)]


@pytest.mark.parametrize("mode", ["loopback", f"subnet:{HERE}"])
def test_profile_is_the_default_participant_with_udp_allowlist_and_shm(lan: str, mode: str) -> None:
    root = _parse(profile_xml(mode))
    part = root.find("p:participant", NS)
    assert part is not None and part.get("is_default_profile") == "true"
    assert part.findtext("p:rtps/p:useBuiltinTransports", namespaces=NS) == "false"
    kinds = {d.findtext("p:transport_id", namespaces=NS): d.findtext("p:type", namespaces=NS)
             for d in root.findall(".//p:transport_descriptor", NS)}
    used = [e.text for e in part.findall("p:rtps/p:userTransports/p:transport_id", NS)]
    assert sorted(kinds[u] for u in used) == ["SHM", "UDPv4"]
    assert _allowlist(root) == list(parse_mode(mode))


def test_loopback_discovers_by_unicast_on_127_only() -> None:
    root = _parse(profile_xml("loopback"))
    builtin = root.find("p:participant/p:rtps/p:builtin", NS)
    assert builtin is not None
    addrs = [e.text for e in builtin.iter("{%s}address" % NS["p"])]
    assert addrs == ["127.0.0.1", "127.0.0.1"]  # metatraffic unicast, initial peer
    assert builtin.find("p:metatrafficMulticastLocatorList", NS) is None
    assert _allowlist(root) == ["127.0.0.1"]


def test_subnet_allows_the_address_and_loopback(lan: str) -> None:
    assert parse_mode(f"subnet:{lan}") == (lan, "127.0.0.1")
    assert _parse(profile_xml(f"subnet:{lan}")).find("p:participant/p:rtps/p:builtin", NS) is None


def test_shipped_profile_is_the_generated_one() -> None:
    assert (msg_config_dir() / "dds" / "loopback.xml").read_text(encoding="utf-8") == profile_xml("loopback")


def test_transport_env_writes_once(tmp_path: Path, lan: str) -> None:
    env = transport_env("loopback", tmp_path / "dds")
    path = Path(env[PROFILE_ENV])
    assert env == {PROFILE_ENV: str(tmp_path / "dds" / "loopback.xml")}
    assert path.read_text(encoding="utf-8") == profile_xml("loopback")
    stamp = path.stat().st_mtime_ns
    assert transport_env("loopback", tmp_path / "dds") == env
    assert path.stat().st_mtime_ns == stamp
    sub = Path(transport_env(f"subnet:{lan}", tmp_path / "dds")[PROFILE_ENV])
    assert sub.name == f"subnet-{lan}.xml" and lan in sub.read_text(encoding="utf-8")
    assert sorted(p.name for p in (tmp_path / "dds").iterdir()) == ["loopback.xml", sub.name]


def test_transport_env_any_has_no_profile(tmp_path: Path) -> None:
    assert transport_env("any", tmp_path) == {}
    assert list(tmp_path.iterdir()) == []


def test_loopback_is_local_for_real() -> None:
    from ris_twin.io import dds

    assert dds._is_local("127.0.0.1")  # noqa: SLF001
    assert not dds._is_local("198.51.100.7")  # noqa: SLF001 - TEST-NET-2, no host has it


@pytest.mark.parametrize(("mode", "match"), [
    ("localhost", r"dds_mode = 'localhost': must be one of loopback, subnet:<IPv4 address of this host>, any"),
    ("subnet", r"dds_mode = 'subnet': must be one of loopback"),
    ("subnet:", r"dds_mode = 'subnet:': must be one of"),
    ("subnet:10.0.0", r"'subnet:10.0.0': not an IPv4 address; must be one of loopback"),
    ("subnet:127.0.0.1", r"needs the address of a network interface \(use loopback for 127.x\)"),
    ("subnet:0.0.0.0", r"needs the address of a network interface"),
    ("subnet:198.51.100.7", r"'subnet:198.51.100.7': no interface of this host has that address"),
])
def test_bad_mode_refused(mode: str, match: str) -> None:
    with pytest.raises(DdsModeError, match=match):
        transport_env(mode)


def test_any_has_no_profile_text() -> None:
    with pytest.raises(DdsModeError, match=r"dds_mode = 'any': has no profile \(Fast DDS defaults\)"):
        profile_xml("any")


def test_error_names_its_source() -> None:
    with pytest.raises(DdsModeError, match=r"dds_mode = 'lan' \(RIS_TWIN_DDS\): must be one of"):
        parse_mode("lan", "RIS_TWIN_DDS")
