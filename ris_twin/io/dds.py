"""Which network interfaces DDS may use: a Fast DDS XML profile per transport mode, and its environment.

Three modes (``MODES``):

* ``loopback`` (default): one UDPv4 transport allowed on 127.0.0.1 only, plus shared memory (same-host
  throughput); discovery by unicast on 127.0.0.1 (initial peer 127.0.0.1, no multicast locators), so
  the profile keeps a participant on this host even without ``ROS_AUTOMATIC_DISCOVERY_RANGE``.
* ``subnet:<IPv4>``: UDPv4 allowed on that address of this host and on 127.0.0.1, plus shared memory;
  discovery is left to ``ROS_AUTOMATIC_DISCOVERY_RANGE`` / ``ROS_STATIC_PEERS`` (for lab networks).
* ``any``: no profile, Fast DDS defaults (every interface).

A profile reaches Fast DDS 2.14 (ROS 2 Jazzy) through ``FASTRTPS_DEFAULT_PROFILES_FILE`` (``PROFILE_ENV``);
its participant profile is the default one (``is_default_profile="true"``), which rmw_fastrtps starts
from. No rclpy here.

References:
    Fast DDS 2.14 docs, "XML profiles" (participant, transport_descriptors, interfaces/allowlist) and
    "Environment variables" (FASTRTPS_DEFAULT_PROFILES_FILE).
"""
from __future__ import annotations

import ipaddress
import os
import socket
from pathlib import Path

from ris_twin.io.errors import IoError

__all__ = ["MODES", "PROFILE_ENV", "DdsModeError", "cache_dir", "parse_mode", "profile_xml", "transport_env"]

PROFILE_ENV = "FASTRTPS_DEFAULT_PROFILES_FILE"
HEARTBEAT_NS = 100_000_000
"""Writers' heartbeat period (ns). Fast DDS' default 3 s is when a reliable writer learns what its
readers have: the table source's end-of-run wait for acknowledgements took 1.5-2 s (its 2-s limit)
with it, 0.07 s with 0.1 s. On loopback the extra heartbeats cost nothing measurable."""
MODES = ("loopback", "subnet:<IPv4 address of this host>", "any")
LOOPBACK = "127.0.0.1"
MAX_INITIAL_PEERS_RANGE = 32  # participants probed per peer address (rmw_fastrtps uses 32 for LOCALHOST)


class DdsModeError(IoError):
    """A DDS transport mode that is not one of ``MODES`` (or names an address this host lacks)."""


def parse_mode(mode: str, source: str | None = None) -> tuple[str, ...]:
    """The allowlisted addresses of ``mode``: ``()`` for ``any``.

    Args:
        mode: ``loopback``, ``subnet:<IPv4>`` or ``any``.
        source: where the mode came from (option, env var), for the error.

    Raises:
        DdsModeError: an unknown mode, a malformed or loopback address, or one no interface here has.
    """
    allowed = ", ".join(MODES)
    if mode == "loopback":
        return (LOOPBACK,)
    if mode == "any":
        return ()
    kind, _, addr = mode.partition(":")
    if kind != "subnet" or not addr:
        raise DdsModeError("dds_mode", mode, f"must be one of {allowed}", source) from None
    try:
        ip = ipaddress.IPv4Address(addr)
    except ValueError:
        raise DdsModeError("dds_mode", mode, f"not an IPv4 address; must be one of {allowed}", source) from None
    if ip.is_loopback or ip.is_multicast or ip.is_unspecified:
        raise DdsModeError("dds_mode", mode, "needs the address of a network interface (use loopback for 127.x)",
                           source) from None
    if not _is_local(str(ip)):
        raise DdsModeError("dds_mode", mode, "no interface of this host has that address", source) from None
    return (str(ip), LOOPBACK)


def _is_local(addr: str) -> bool:
    """Whether a UDP socket can bind ``addr`` (i.e. an interface of this host has it)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.bind((addr, 0))
        except OSError:
            return False
    return True


def profile_xml(mode: str = "loopback") -> str:
    """The Fast DDS XML profile of ``mode`` (not for ``any``, which has none).

    Raises:
        DdsModeError: a bad mode, or ``any``.
    """
    addrs = parse_mode(mode)
    if not addrs:
        raise DdsModeError("dds_mode", mode, "has no profile (Fast DDS defaults)") from None
    allow = "\n".join(f'          <interface name="{a}"/>' for a in addrs)
    builtin = "" if mode != "loopback" else f"""
      <builtin>
        <metatrafficUnicastLocatorList>
          <locator><udpv4><address>{LOOPBACK}</address></udpv4></locator>
        </metatrafficUnicastLocatorList>
        <initialPeersList>
          <locator><udpv4><address>{LOOPBACK}</address></udpv4></locator>
        </initialPeersList>
      </builtin>"""
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<!-- ris_twin DDS profile, mode {mode} (written by ris_twin.io.dds; Fast DDS 2.14). -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>ris_twin_udp</transport_id>
      <type>UDPv4</type>
      <maxInitialPeersRange>{MAX_INITIAL_PEERS_RANGE}</maxInitialPeersRange>
      <interfaces>
        <allowlist>
{allow}
        </allowlist>
      </interfaces>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>ris_twin_shm</transport_id>
      <type>SHM</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="ris_twin_{mode.partition(':')[0]}" is_default_profile="true">
    <rtps>{builtin}
      <userTransports>
        <transport_id>ris_twin_udp</transport_id>
        <transport_id>ris_twin_shm</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
  <data_writer profile_name="ris_twin_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>{HEARTBEAT_NS}</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
"""


def cache_dir() -> Path:
    """Where profiles are written by default: ``$XDG_CACHE_HOME/ris_twin/dds`` (``~/.cache/...``)."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "ris_twin" / "dds"


def transport_env(mode: str = "loopback", folder: Path | None = None) -> dict[str, str]:
    """The environment variables that put DDS in ``mode``; writes the profile into ``folder``.

    ``any`` gives ``{}``: the caller should then also drop an inherited ``PROFILE_ENV``. The profile is
    rewritten only when its text changed (concurrent processes read a complete file).

    Args:
        mode: ``loopback``, ``subnet:<IPv4>`` or ``any``.
        folder: where the XML goes; default :func:`cache_dir`.

    Returns:
        ``{PROFILE_ENV: path}``, or ``{}`` for ``any``.

    Raises:
        DdsModeError: a bad mode.
    """
    if not parse_mode(mode):
        return {}
    text = profile_xml(mode)
    folder = cache_dir() if folder is None else folder
    path = folder / f"{mode.replace(':', '-')}.xml"
    if not path.is_file() or path.read_text(encoding="utf-8") != text:
        folder.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(text, encoding="utf-8")
        tmp.replace(path)
    return {PROFILE_ENV: str(path)}
