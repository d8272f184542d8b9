"""bag -> rrd: rerun rrd verify passes, entities and row counts as logged, the blueprint, errors."""
from __future__ import annotations

import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

from ris_twin.viz import MissingTopicsError, bag_to_rrd, default_blueprint
from ris_twin.viz.rerun_scene import impacts_of, rerun_binary
from ris_twin.viz._series import decimate

RERUN = rerun_binary()


def _stats(rrd: Path) -> str:
    out = subprocess.run([RERUN, "rrd", "stats", str(rrd)], capture_output=True, text=True, check=True, timeout=60)
    return out.stdout


def test_rrd_verifies_and_holds_the_entities(eq_bag: Path, eq_test, tmp_path: Path) -> None:
    rep = bag_to_rrd(eq_bag, tmp_path / "eq.rrd", series_rate_hz=None)
    assert rep.rrd_path.is_file()
    assert rep.open_command == f"rerun {tmp_path / 'eq.rrd'}"
    v = subprocess.run([RERUN, "rrd", "verify", str(rep.rrd_path)], capture_output=True, text=True, timeout=60)
    assert v.returncode == 0, v.stderr
    n = len(eq_test)
    assert rep.samples == n
    assert rep.rows["plots/displacement/u_long"] == n
    assert rep.rows["plots/balls/ball_1"] == n
    assert rep.frames == len(range(0, n, round(1024 / 30)))
    stats = _stats(rep.rrd_path)
    for ent in ("/world/table", "/world/table/platform", "/world/table/platform/cabinets", "/world/table/bowls",
                "/world/table/balls", "/world/table/trails", "/world/table/platform_measured",
                "/plots/displacement/u_long", "/plots/displacement/u_long_measured", "/plots/rotation/theta",
                "/plots/cabinet_accel/a_1_g", "/plots/cabinet_accel/limit_0.25", "/plots/balls/r_max",
                "/plots/table/d_long", "/loop/path", "/loop/now", "/alarms"):
        assert re.search(rf"^{re.escape(ent)}: \d+", stats, re.M), ent
    assert re.search(r"^num_rows = ", stats, re.M)


def test_series_decimation_counts(eq_bag: Path, eq_test, tmp_path: Path) -> None:
    # rerun 0.41's Python SDK has no dataframe reader: counts come from the report, entities from `rrd stats`
    rep = bag_to_rrd(eq_bag, tmp_path / "dec.rrd", series_rate_hz=256.0)
    assert rep.rows["plots/displacement/u_long"] == len(eq_test) // 4 + (len(eq_test) % 4 > 0)
    assert "/plots/displacement/u_long" in _stats(rep.rrd_path)


def test_peak_preserving_decimation() -> None:
    t = np.arange(1000) / 1000.0
    v = np.zeros(1000)
    v[501] = 5.0
    tt, vv = decimate(t, v, 8)
    assert vv.max() == 5.0 and tt[np.argmax(vv)] == t[501]
    assert tt.size == 125


def test_impacts_are_rising_edges_after_a_quiet_time() -> None:
    t = np.arange(10) * 0.1
    r = np.array([[0.0], [0.1], [0.1], [0.0], [0.1], [0.0], [0.0], [0.0], [0.1], [0.0]])
    k, b = impacts_of(t, r, 0.09, quiet_s=0.25)
    assert k.tolist() == [1, 8] and b.tolist() == [0, 0]


def test_blueprint_builds_for_any_n() -> None:
    for n in (1, 2, 8):
        assert default_blueprint(n) is not None


def test_missing_topics_lists_what_is_there(tmp_path: Path) -> None:
    from ris_twin.io import BagWriter, load_contract

    bag = tmp_path / "info_only.mcap"
    with BagWriter(bag, load_contract()) as w:
        w.write("/ris/test_info", {"data": "{}"}, 10**9)
    with pytest.raises(MissingTopicsError, match=r"/ris/table/motion.*holds: /ris/test_info \(std_msgs/msg/String\)"):
        bag_to_rrd(bag, tmp_path / "x.rrd")
