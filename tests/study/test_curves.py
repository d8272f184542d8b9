"""Performance-curve (break point) logic on hand-made tables."""
from __future__ import annotations

import math

import pandas as pd
import pytest

from ris_twin.study import StudyError, classify, performance_curves


def _table(statuses: dict[tuple[int, float], list[str]], scales: list[float]) -> pd.DataFrame:
    rows = []
    for (n, e), sts in statuses.items():
        for s, st in zip(scales, sts):
            rows.append({"motion": "m", "scale": s, "n_cabinets": n, "ecc_m": e, "direction_deg": 90.0, "status": st})
    return pd.DataFrame(rows)


def test_break_scale_definitions() -> None:
    scales = [20.0, 40.0, 60.0, 80.0]
    df = _table({(1, 0.0): ["ok", "accel", "impact", "impact"],      # first impact at 60 -> 40
                 (2, 0.0): ["ok", "ok", "ok", "ok"],                 # none -> 80, censored
                 (4, 0.0): ["impact", "ok", "ok", "ok"],             # lowest impacts -> 0, non-monotone
                 (8, 0.0): ["ok", "impact", "ok", "impact"]}, scales)  # chaos above first impact
    c = performance_curves(df.sample(frac=1.0, random_state=3)).set_index("n_cabinets")
    assert c.loc[1, "break_scale"] == 40.0 and c.loc[1, "first_impact_scale"] == 60.0
    assert not c.loc[1, "censored"] and not c.loc[1, "non_monotone"]
    assert c.loc[2, "break_scale"] == 80.0 and c.loc[2, "censored"] and math.isnan(c.loc[2, "first_impact_scale"])
    assert c.loc[4, "break_scale"] == 0.0 and c.loc[4, "non_monotone"]
    assert c.loc[8, "break_scale"] == 20.0 and c.loc[8, "non_monotone"]
    assert (c["n_scales"] == 4).all()


def test_status_from_displacement_and_impact() -> None:
    df = pd.DataFrame({"motion": "m", "scale": [10.0, 20.0, 30.0], "n_cabinets": 1, "ecc_m": 0.0,
                       "direction_deg": 0.0, "d_max_m": [0.10, 0.181, 0.1], "impact": [False, False, True]})
    assert performance_curves(df)["break_scale"].tolist() == [10.0]


def test_classify_colour_code() -> None:
    assert classify(0.18, 0.1, False) == "impact"
    assert classify(0.10, 0.1, True) == "impact"
    assert classify(0.10, 0.31, False) == "accel"
    assert classify(0.10, 0.29, False) == "ok"


def test_missing_columns() -> None:
    with pytest.raises(StudyError, match="missing columns"):
        performance_curves(pd.DataFrame({"scale": [1.0]}))
