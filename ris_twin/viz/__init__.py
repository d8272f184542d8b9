"""ris_twin.viz: the Rerun scene of a bag (MCAP -> RRD), test analysis reports, matplotlib figures.

``figures.plot_run`` is the simulation figure; ``bag_to_rrd`` the Rerun recording; ``analyze_run``
the peak/free-response/comparison analysis; ``add_*_arguments``/``run_*_cli`` the ``ris-twin view``
and ``ris-twin analyze`` entry points. Names are imported lazily, so ``ris_twin.viz.figures`` (used
by ``ris-twin simulate``) does not load rerun.
"""
from __future__ import annotations

import importlib
from typing import Any

__all__ = [
    "Analysis",
    "MissingTopicsError",
    "RrdReport",
    "RunData",
    "VizError",
    "add_analyze_arguments",
    "add_view_arguments",
    "analyze_run",
    "bag_to_rrd",
    "default_blueprint",
    "load_run",
    "run_analyze_cli",
    "run_view_cli",
    "write_test_bag",
]

_WHERE = {
    "Analysis": "analysis", "analyze_run": "analysis", "default_blueprint": "blueprint",
    "add_analyze_arguments": "commands", "add_view_arguments": "commands", "run_analyze_cli": "commands",
    "run_view_cli": "commands", "MissingTopicsError": "errors", "VizError": "errors", "RrdReport": "rerun_scene",
    "bag_to_rrd": "rerun_scene", "RunData": "ris_twin.twin.recorded", "load_run": "ris_twin.twin.recorded", "write_test_bag": "testbag",
}


def __getattr__(name: str) -> Any:
    mod = _WHERE.get(name)
    if mod is None:
        msg = f"module 'ris_twin.viz' has no attribute {name!r}"
        raise AttributeError(msg)
    return getattr(importlib.import_module(mod if "." in mod else f"ris_twin.viz.{mod}"), name)
