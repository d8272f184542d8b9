"""The launch file compiles (launch_ros is not in the venv) and the params files match the nodes' tables."""
from __future__ import annotations

import py_compile
from pathlib import Path

import yaml

from ris_twin.nodes._config import SOURCE_PARAMS, TWIN_PARAMS

REPO = Path(__file__).resolve().parents[2]


def test_launch_file_compiles() -> None:
    py_compile.compile(str(REPO / "launch" / "twin.launch.py"), doraise=True)


def test_params_files_name_only_declared_parameters() -> None:
    for node, specs in (("table_source", SOURCE_PARAMS), ("twin", TWIN_PARAMS)):
        doc = yaml.safe_load((REPO / "msg_config" / "params" / f"{node}.yaml").read_text())
        names = set(doc[node]["ros__parameters"])
        declared = {s.name for s in specs}
        assert names <= declared, names - declared
        assert declared - names <= {"topics"}, declared - names
