"""The launch file compiles (launch_ros is not in the venv) and the params files match the nodes' tables."""
from __future__ import annotations

import py_compile
from pathlib import Path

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
