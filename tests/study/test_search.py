"""The hunt-and-fill search on synthetic responses whose limit states are known exactly."""
from __future__ import annotations

import math

import pytest

from ris_twin.study.errors import StudyError
from ris_twin.study.search import ConfigSearch, SearchOptions, hunt_scales, parse_limit_states, run_search

STATES = parse_limit_states("impact,0.25,0.30,0.33")


def synthetic(threshold: float = 67.3, gain_g: float = 0.005, safe_band: tuple[float, float] | None = None,
              calls: list[int] | None = None):  # type: ignore[no-untyped-def]
    """Impact at scale >= threshold (except inside safe_band), a_max = gain_g * scale."""
    def ev(trials):  # type: ignore[no-untyped-def]
        if calls is not None:
            calls.append(len(trials))
        out = []
        for t in trials:
            s = t.scale
            hit = s >= threshold and not (safe_band and safe_band[0] <= s < safe_band[1])
            a = gain_g * s
            out.append({"trial_id": t.trial_id, "motion": t.motion, "scale": s, "n_cabinets": t.n_cabinets,
                        "ecc_m": t.ecc_m, "direction_deg": t.direction_deg, "a_max_g": a,
                        "status": "impact" if hit else ("accel" if a > 0.3 else "ok")})
        return out
    return ev


def caps_by_state(caps):  # type: ignore[no-untyped-def]
    return {c["limit_state"]: c for c in caps}


def test_hunt_sequence_grows_and_ends_at_the_ceiling():
    assert hunt_scales(SearchOptions()) == [10, 20, 35, 55, 80, 110, 145, 185, 230, 280, 300]
    assert hunt_scales(SearchOptions(first=5, step=5, growth=0, scale_max=20)) == [5, 10, 15, 20]


def test_monotone_capacities_are_bracketed_to_the_tolerance():
    opts = SearchOptions(states=STATES)
    rows, caps = run_search([("rec", 1, 0.0, 90.0)], synthetic(), opts, 0.002)
    c = caps_by_state(caps)
    exact = {"impact": 67.3, "a>0.25g": 50.0, "a>0.30g": 60.0, "a>0.33g": 66.0}
    for name, x in exact.items():
        lo, hi = c[name]["safe_scale"], c[name]["capacity_scale"]
        assert lo < x <= hi or (name != "impact" and lo <= x < hi), (name, lo, hi)
        assert hi - lo <= opts.tol
        assert not c[name]["censored"] and not c[name]["resurrection"]
    assert c["impact"]["n_trials"] == len(rows) == len({r["scale"] for r in rows})
    # the accelerations share the hunt's and the impact bisection's trials: far fewer than 4 searches
    assert len(rows) < 30


def test_a_state_above_the_ceiling_is_censored():
    opts = SearchOptions(states=STATES, scale_max=120.0)
    _rows, caps = run_search([("rec", 1, 0.0, 90.0)], synthetic(threshold=500.0, gain_g=0.001), opts, 0.002)
    for c in caps:
        assert c["censored"] and math.isnan(c["capacity_scale"]) and c["safe_scale"] == 120.0


def test_a_resurrection_is_found_flagged_and_its_upper_edge_bisected():
    # impact from 67.3 %, but 75-95 % impact-free again (the fill above tests 80 and 110)
    opts = SearchOptions(states=STATES)
    _rows, caps = run_search([("rec", 1, 0.0, 90.0)], synthetic(safe_band=(75.0, 95.0)), opts, 0.002)
    c = caps_by_state(caps)["impact"]
    assert c["resurrection"]
    assert 67.3 - opts.tol <= c["safe_scale"] < 67.3 <= c["capacity_scale"] <= 67.3 + opts.tol
    assert 95.0 - opts.tol <= c["last_safe_scale"] < 95.0


def test_after_a_resurrection_the_hunt_goes_on_to_the_next_impact():
    # impact in 40-60 % and from 150 %: the fill (80, 110) is impact-free, the hunt goes on (145 safe,
    # 185 impact) and the upper edge is bisected to 150 %
    def ev(trials):  # type: ignore[no-untyped-def]
        return [{"trial_id": t.trial_id, "scale": t.scale, "a_max_g": 0.1,
                 "status": "impact" if (40.0 <= t.scale < 60.0 or t.scale >= 150.0) else "ok"} for t in trials]

    opts = SearchOptions()
    _rows, caps = run_search([("rec", 1, 0.0, 90.0)], ev, opts, 0.002)
    c = caps[0]
    assert c["resurrection"] and 40.0 <= c["capacity_scale"] <= 40.0 + opts.tol
    assert 150.0 - opts.tol <= c["last_safe_scale"] < 150.0


def test_an_impact_window_between_two_hunt_steps_is_missed_without_other_trials():
    # the limit of any search (documented in docs/ida.md): impact-only, the hunt steps over the
    # 67.3-75 % impact window (55 safe, 80 safe, 110 impact) and the bracket closes on 95 %; above,
    # the accelerations' bisections happened to land in the window and found it
    opts = SearchOptions(fill_above=0)
    _rows, caps = run_search([("rec", 1, 0.0, 90.0)], synthetic(safe_band=(75.0, 95.0)), opts, 0.002)
    assert not caps[0]["resurrection"]
    assert 95.0 <= caps[0]["capacity_scale"] <= 95.0 + opts.tol


def test_a_configuration_searches_the_same_in_any_batch_and_resumes_from_its_log():
    opts = SearchOptions(states=STATES)
    alone_rows, alone_caps = run_search([("a", 2, 0.12, 90.0)], synthetic(threshold=41.0), opts, 0.002)
    configs = [("a", 2, 0.12, 90.0), ("b", 1, 0.0, 0.0), ("c", 4, 0.36, 90.0)]
    calls: list[int] = []
    rows, caps = run_search(configs, synthetic(threshold=41.0, calls=calls), opts, 0.002)
    assert [r["scale"] for r in rows if r["motion"] == "a"] == [r["scale"] for r in alone_rows]
    assert [c for c in caps if c["motion"] == "a"] == alone_caps
    assert max(calls) == 3  # one trial per configuration and round: the lanes' batch
    logged: list[dict] = []
    run_search(configs, synthetic(threshold=41.0), opts, 0.002, on_row=logged.append)
    cache = {r["trial_id"]: r for r in logged[: len(logged) // 2]}  # a run killed half-way
    calls2: list[int] = []
    rows2, caps2 = run_search(configs, synthetic(threshold=41.0, calls=calls2), opts, 0.002, cache=cache)
    assert caps2 == caps and [r["scale"] for r in rows2] == [r["scale"] for r in rows]
    assert sum(calls2) == len(logged) - len(cache)


def test_trial_ids_of_bisected_scales_are_exact_and_say_the_stop_rule():
    s = ConfigSearch(("rec", 1, 0.0, 90.0), SearchOptions(after_impact_s=1.0), 0.002)
    t = s.trial(123.390625)
    assert "s=123.390625|" in t.trial_id and t.trial_id.endswith("|stop=1")
    assert "s=50|" in s.trial(50.0).trial_id
    full = ConfigSearch(("rec", 1, 0.0, 90.0), SearchOptions(after_impact_s=None), 0.002)
    assert "stop" not in full.trial(50.0).trial_id


@pytest.mark.parametrize("text, fragment", [("0.3", "must include 'impact'"), ("impact,x", "'x'"),
                                            ("impact,12", "(0, 10] g")])
def test_limit_state_errors_name_the_option(text, fragment):
    with pytest.raises(StudyError, match="--limit-states") as exc:
        parse_limit_states(text)
    assert fragment in str(exc.value)


def test_limit_states_are_sorted_and_named():
    assert [s.name for s in parse_limit_states("a>0.33g,impact,0.25")] == ["impact", "a>0.25g", "a>0.33g"]


@pytest.mark.parametrize("kw, option", [({"tol": 0.0}, "--tolerance"), ({"scale_max": 2000.0}, "--scale-max"),
                                        ({"first": 400.0}, "--hunt-first"), ({"fill_above": -1}, "--fill-above"),
                                        ({"step": math.nan}, "--hunt-step")])
def test_search_options_are_checked(kw, option):
    with pytest.raises(StudyError, match=option):
        SearchOptions(**kw)


def test_the_progress_estimate_converges_on_the_trials_run():
    opts = SearchOptions(states=STATES)
    seen: list[tuple[int, int]] = []
    rows, _caps = run_search([("a", 1, 0.0, 90.0), ("b", 2, 0.12, 0.0)], synthetic(threshold=41.0), opts, 0.002,
                             on_round=lambda done, total: seen.append((done, total)))
    assert seen[-1] == (len(rows), len(rows))
    assert all(total >= done for done, total in seen)
    assert [d for d, _t in seen] == sorted(d for d, _t in seen)
    # half-way through, the estimate is within a factor 2 of the truth
    mid = seen[len(seen) // 2]
    assert 0.5 * len(rows) <= mid[1] <= 2.0 * len(rows)
