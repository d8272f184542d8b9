"""Performance curves (thesis Ch. 5.6.4, Fig 5.11): the largest scale without impact per configuration.

Definition used here (the thesis' "break point"): within one configuration (motion, N, e, direction)
the trials are ordered by scale; the *break scale* is the largest tested scale such that it and
every lower tested scale meet the displacement capacity criterion (status is not ``impact``:
d_max < 18 cm and no ball past the lip of either of its bowls, ``model.LipOffsets``). Equivalently,
the scale one grid step below the first impact. A later scale that happens to be impact-free again
(post-impact chaos, or the record's nonlinear response) does not raise it: a design chart must be
safe for every lower intensity.
If the lowest tested scale already impacts, the break scale is 0. If no tested scale impacts the
value is the largest tested scale and ``censored`` is True (the true limit lies above the grid).
"""
from __future__ import annotations

import math

import pandas as pd

from ris_twin.study.errors import StudyError

__all__ = ["performance_curves", "CONFIG_COLUMNS"]

CONFIG_COLUMNS = ["motion", "n_cabinets", "ecc_m", "direction_deg"]


def performance_curves(results: pd.DataFrame) -> pd.DataFrame:
    """Break scale per configuration.

    Args:
        results: one row per trial with at least ``motion, scale, n_cabinets, ecc_m, direction_deg``
            and either ``status`` or (``d_max_m``, ``impact``).

    Returns:
        One row per configuration: the config columns, ``break_scale`` (%), ``first_impact_scale``
        (%, NaN if none), ``censored`` (no impact up to the largest scale), ``non_monotone`` (an
        impact-free trial above the first impact) and ``n_scales``.

    Raises:
        StudyError: a required column is missing.
    """
    need = set(CONFIG_COLUMNS) | {"scale"}
    missing = sorted(need - set(results.columns))
    if missing:
        raise StudyError("results", missing, "missing columns for performance_curves")
    df = results.copy()
    if "status" in df.columns:
        hit = df["status"] == "impact"
    elif {"d_max_m", "impact"} <= set(df.columns):
        hit = df["impact"].astype(bool) | (df["d_max_m"] >= 0.18)
    else:
        raise StudyError("results", sorted(df.columns), "needs a 'status' or 'd_max_m' and 'impact' column")
    df["_hit"] = hit.to_numpy()
    rows = []
    for key, g in df.groupby(CONFIG_COLUMNS, sort=True):
        g = g.sort_values("scale")
        scales = g["scale"].to_numpy(dtype=float)
        hits = g["_hit"].to_numpy(dtype=bool)
        if hits.any():
            k = int(hits.argmax())
            first = float(scales[k])
            brk = float(scales[k - 1]) if k > 0 else 0.0
            non_mono = bool((~hits[k:]).any())
            censored = False
        else:
            first, brk, non_mono, censored = math.nan, float(scales[-1]), False, True
        rows.append(dict(zip(CONFIG_COLUMNS, key), break_scale=brk, first_impact_scale=first,
                         censored=censored, non_monotone=non_mono, n_scales=len(scales)))
    return pd.DataFrame(rows, columns=[*CONFIG_COLUMNS, "break_scale", "first_impact_scale", "censored",
                                       "non_monotone", "n_scales"])
