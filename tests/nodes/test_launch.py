"""The launch file compiles (launch_ros is not in the venv) and the params files match the nodes' tables."""
from __future__ import annotations

import py_compile
from pathlib import Path

import pytest
import yaml

from ris_twin.nodes._config import SOURCE_PARAMS, TWIN_PARAMS
from ris_twin.nodes._udp_config import UDP_PARAMS
from ris_twin.nodes.viewer import VIEWER_PARAMS

REPO = Path(__file__).resolve().parents[2]


def test_launch_files_compile() -> None:
    for name in ("twin.launch.py", "lab.launch.py"):
        py_compile.compile(str(REPO / "launch" / name), doraise=True)


def test_params_files_name_only_declared_parameters() -> None:
    for node, specs in (("table_source", SOURCE_PARAMS), ("twin", TWIN_PARAMS), ("udp_source", UDP_PARAMS),
                        ("viewer", VIEWER_PARAMS)):
        doc = yaml.safe_load((REPO / "msg_config" / "params" / f"{node}.yaml").read_text())
        names = set(doc[node]["ros__parameters"])
        declared = {s.name for s in specs}
        assert names <= declared, names - declared
        assert declared - names <= {"topics"}, declared - names


def test_twin_accel_point_parameter() -> None:
    """``accel_point`` (issue 12): centroid by default, mass_centre on request, anything else refused
    naming the parameter; it reaches the engine's AlarmConfig."""
    from ris_twin.nodes._config import TwinNodeConfig
    from ris_twin.nodes._params import NodeConfigError

    values = {p.name: p.default for p in TWIN_PARAMS}
    assert TwinNodeConfig.from_values(values).alarm_config().accel_point == "centroid"
    cfg = TwinNodeConfig.from_values({**values, "accel_point": "mass_centre"})
    assert cfg.session_config().alarms.accel_point == "mass_centre"
    with pytest.raises(NodeConfigError, match=r"accel_point = 'G': must be one of centroid, mass_centre"):
        TwinNodeConfig.from_values({**values, "accel_point": "G"})
