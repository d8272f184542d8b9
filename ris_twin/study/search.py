"""Break points by search: incremental dynamic analysis with hunt-and-fill (issue 13).

Vamvatsikos & Cornell (2002, "Incremental dynamic analysis", EESD 31; 2004, "Applied incremental
dynamic analysis", Earthquake Spectra 20) trace each record's IDA curve with a *hunt-and-fill*
search instead of a fixed grid: step the intensity up with a growing step until the limit state is
reached (hunt), then bisect the last bracket (fill). Here, per configuration (record, N, e,
direction), one search finds the first scale (% of the record) at which each limit state is
reached:

* ``impact`` — the thesis' red status: a ball past the lip of either bowl or d_max >= 18 cm
  (``runner.classify``);
* ``a>0.25g``, ``a>0.30g``, ``a>0.33g`` — the acceleration criteria of Ch. 5.5.2: a_max (eq 5.7 at
  the cabinet centroids) above the limit, *or* impact (an impact fails every criterion, as the
  thesis' colour code: red over yellow).

**Hunt.** Scales ``first, first + step, first + 2 step + growth, ...`` (the step grows by
``growth`` each time, so a strong record is bracketed in few trials and a weak one still gets
steps of ``step`` where its curve starts), up to ``scale_max``, until the trial impacts. Impact is
the most severe state, so the hunt brackets every state.

**Fill.** Every trial of a configuration is an observation for every state. A state's bracket is
``hi`` = the lowest observed scale that reaches it and ``lo`` = the highest observed scale below
``hi`` that does not (0 % if none: the platform is at rest). The search bisects the widest bracket
until every bracket is at most ``tol`` wide (default 0.5 % of the record's scale). The capacity is
``hi`` (the lowest scale *seen* to fail), ``safe_scale`` is ``lo``.

**Resurrection.** An IDA curve need not be monotone: a record scaled up can miss the lip it hit at a
lower scale ("resurrection", Vamvatsikos & Cornell 2002, Sec. 5). After the brackets close, the
search tests the ``fill_above`` hunt steps after the hunt's impact (capped at ``scale_max``). If
one of them does not impact, the configuration is flagged ``resurrection``, the hunt goes on above
it to the next impact (or the ceiling) and the upper edge of that impact-free range is bisected to
``tol`` too: ``last_safe_scale`` is the largest scale tested without impact. Both are reported; the first impact stays the capacity, because
a design must be safe at every lower intensity (the rule of ``curves.performance_curves`` on the grid).

A state never reached up to ``scale_max`` is ``censored`` (its capacity is above the ceiling; the
fragility fit treats it so, ``study.fragility``).

The search is a pure function of the observations, so a configuration's trials (and hence its
result) do not depend on which other configurations ran in the same batch, on the scheduler, or on
a resume from ``partial.csv`` (the evaluations come from the same deterministic kernel).
"""
from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from ris_twin.study.errors import StudyError
from ris_twin.study.grid import Trial

__all__ = ["LimitState", "SearchOptions", "ConfigSearch", "CAPACITY_COLUMNS", "parse_limit_states",
           "run_search", "hunt_scales"]

IMPACT = "impact"


@dataclass(frozen=True, slots=True)
class LimitState:
    """A limit state: ``impact``, or ``a_max > limit_g`` (or impact)."""

    name: str
    limit_g: float | None = None

    def reached(self, row: Mapping[str, Any]) -> bool:
        """Whether a trial's result row reaches this state."""
        if row["status"] == "impact":
            return True
        return self.limit_g is not None and float(row["a_max_g"]) > self.limit_g


def parse_limit_states(text: str, option: str = "--limit-states") -> tuple[LimitState, ...]:
    """``impact,0.25,0.30,0.33`` -> the states (impact always first; limits in g, in (0, 10]).

    Raises:
        StudyError: an unknown token, a limit outside (0, 10] g, or no ``impact``.
    """
    out: dict[str, LimitState] = {}
    for tok in (t.strip() for t in text.split(",")):
        if not tok:
            continue
        if tok == IMPACT:
            out[IMPACT] = LimitState(IMPACT)
            continue
        try:
            g = float(tok.removeprefix("a>").removesuffix("g"))
        except ValueError:
            raise StudyError(option, text, f"{tok!r}: each state is 'impact' or an acceleration limit in g "
                                           "such as 0.3") from None
        if not (math.isfinite(g) and 0.0 < g <= 10.0):
            raise StudyError(option, text, f"{tok!r}: an acceleration limit must be in (0, 10] g")
        out[f"a>{g:.2f}g"] = LimitState(f"a>{g:.2f}g", g)
    if IMPACT not in out:
        raise StudyError(option, text, "must include 'impact' (the hunt runs until the first impact)")
    accel = sorted((s for s in out.values() if s.limit_g is not None), key=lambda s: s.limit_g or 0.0)
    return (out[IMPACT], *accel)


@dataclass(frozen=True, slots=True)
class SearchOptions:
    """How the search walks the scale axis (all in % of the record's scale).

    Attributes:
        tol: final bracket width (default 0.5 %).
        first: first hunt scale.
        step: first hunt step.
        growth: the hunt step grows by this at every step.
        scale_max: ceiling; a state not reached up to it is censored.
        fill_above: trials above the first impact that look for a resurrection.
        states: the limit states (impact first).
        after_impact_s: a trial stops this long after its first impact (None: the whole record).
    """

    tol: float = 0.5
    first: float = 10.0
    step: float = 10.0
    growth: float = 5.0
    scale_max: float = 300.0
    fill_above: int = 2
    states: tuple[LimitState, ...] = (LimitState(IMPACT),)
    after_impact_s: float | None = 1.0

    def __post_init__(self) -> None:
        checks = (("--tolerance", self.tol, 0.01 <= self.tol <= 50.0, "must be in [0.01, 50] %"),
                  ("--hunt-first", self.first, 0.0 < self.first <= self.scale_max, "must be in (0, --scale-max] %"),
                  ("--hunt-step", self.step, 0.0 < self.step <= 1000.0, "must be in (0, 1000] %"),
                  ("--hunt-growth", self.growth, 0.0 <= self.growth <= 1000.0, "must be in [0, 1000] %"),
                  ("--scale-max", self.scale_max, 0.0 < self.scale_max <= 1000.0, "must be in (0, 1000] %"),
                  ("--fill-above", self.fill_above, 0 <= self.fill_above <= 20, "must be in [0, 20]"))
        for name, value, ok, rule in checks:
            if not (isinstance(value, (int, float)) and math.isfinite(value) and ok):
                raise StudyError(name, value, rule)
        if not self.states or self.states[0].name != IMPACT:
            raise StudyError("--limit-states", [s.name for s in self.states], "must start with 'impact'")


def hunt_scales(opts: SearchOptions) -> list[float]:
    """The hunt sequence: first, first + step, + step + growth, ... capped by (and ending at) scale_max."""
    out, s, h = [], opts.first, opts.step
    while s < opts.scale_max:
        out.append(round(s, 9))
        s, h = s + h, h + opts.growth
    out.append(opts.scale_max)
    return out


CAPACITY_COLUMNS = ["motion", "n_cabinets", "ecc_m", "direction_deg", "limit_state", "capacity_scale",
                    "safe_scale", "censored", "scale_max", "resurrection", "last_safe_scale", "n_trials"]
"""Columns of capacities.csv, one row per (configuration, limit state); see :meth:`ConfigSearch.capacities`."""


@dataclass
class ConfigSearch:
    """The hunt-and-fill search of one configuration (module docstring), driven by observations.

    Call :meth:`next_scale`, run that trial, give its row to :meth:`observe`; repeat until
    :meth:`next_scale` returns None, then read :meth:`capacities`.
    """

    config: tuple[str, int, float, float]
    opts: SearchOptions
    dt: float
    obs: dict[float, dict[str, Any]] = field(default_factory=dict)
    _hunt: list[float] = field(default_factory=list)
    _hunting: bool = True

    def __post_init__(self) -> None:
        self._hunt = hunt_scales(self.opts)

    def trial(self, scale: float) -> Trial:
        """The trial of this configuration at ``scale`` (%)."""
        m, n, e, d = self.config
        return Trial(m, float(scale), n, e, d, self.dt, self.opts.after_impact_s)

    def _reached(self, state: LimitState) -> list[float]:
        return sorted(s for s, r in self.obs.items() if state.reached(r))

    def bracket(self, state: LimitState) -> tuple[float, float | None]:
        """(lo, hi): hi the lowest observed scale reaching ``state`` (None: none yet), lo the highest
        observed scale below hi that does not (0 if none)."""
        hits = self._reached(state)
        hi = hits[0] if hits else None
        safe = [s for s, r in self.obs.items() if (hi is None or s < hi) and not state.reached(r)]
        return (max(safe) if safe else 0.0), hi

    def _upper_edge(self) -> tuple[float, float | None] | None:
        """The impact-free range above the first impact: (largest safe scale, next impact above it)."""
        impact = self.opts.states[0]
        _, hi = self.bracket(impact)
        if hi is None:
            return None
        safe_above = [s for s, r in self.obs.items() if s > hi and not impact.reached(r)]
        if not safe_above:
            return None
        a = max(safe_above)
        above = [s for s, r in self.obs.items() if s > a and impact.reached(r)]
        return a, (min(above) if above else None)

    def next_scale(self) -> float | None:
        """The next scale to test, or None when the search is over."""
        o = self.opts
        if self._hunting:
            for s in self._hunt:
                if s not in self.obs:
                    return s
            self._hunting = False
        widest, mid = o.tol, None
        for state in o.states:
            lo, hi = self.bracket(state)
            if hi is not None and hi - lo > widest:
                widest, mid = hi - lo, 0.5 * (lo + hi)
        if mid is not None:
            return mid
        impact = o.states[0]
        _, hi = self.bracket(impact)
        if hi is None:
            return None
        # fill above: the fill_above hunt steps after the hunt's own impact (resurrection check)
        hunt_hit = min((s for s in self._hunt if s in self.obs and impact.reached(self.obs[s])), default=hi)
        for s in [s for s in self._hunt if s > hunt_hit][: o.fill_above]:
            if s not in self.obs:
                return s
        edge = self._upper_edge()
        if edge is not None:
            a, b = edge
            if b is None:  # impact-free above the first impact: hunt on to the range's upper edge
                return next((s for s in self._hunt if s > a and s not in self.obs), None)
            if b - a > o.tol:
                return 0.5 * (a + b)
        return None

    def remaining(self) -> int:
        """An estimate of the trials this search still needs (for a progress bar's ETA, never for
        the search itself): the bisections of the open brackets, the fill above the impact and, while
        hunting, one more hunt step with the bisection of its bracket."""
        o = self.opts

        def halvings(width: float) -> int:
            return max(0, math.ceil(math.log2(width / o.tol))) if width > o.tol else 0

        if self._hunting:
            return 1 + halvings(o.step + o.growth * len(self.obs)) + o.fill_above
        open_brackets = {self.bracket(state) for state in o.states}  # states with one bracket bisect together
        need = sum(halvings(hi - lo) for lo, hi in open_brackets if hi is not None)
        _, hi = self.bracket(o.states[0])
        return need + (0 if hi is None else max(0, o.fill_above - sum(1 for s in self.obs if s > hi)))

    def observe(self, scale: float, row: Mapping[str, Any]) -> None:
        """Record the result ``row`` of the trial at ``scale``; the hunt ends at its first impact."""
        self.obs[float(scale)] = dict(row)
        if self._hunting and self.opts.states[0].reached(row):
            self._hunting = False

    def capacities(self) -> list[dict[str, Any]]:
        """One row per limit state (:data:`CAPACITY_COLUMNS`).

        ``capacity_scale``: the lowest scale seen to reach the state (NaN if censored);
        ``safe_scale``: the highest scale below it seen not to (the bracket is at most ``tol``);
        ``resurrection``: a scale above the capacity was seen not to reach it;
        ``last_safe_scale``: the largest scale seen not to reach it (> capacity on resurrection).
        """
        m, n, e, d = self.config
        rows = []
        for state in self.opts.states:
            lo, hi = self.bracket(state)
            safe_all = [s for s, r in self.obs.items() if not state.reached(r)]
            last_safe = max(safe_all) if safe_all else 0.0
            rows.append({"motion": m, "n_cabinets": n, "ecc_m": e, "direction_deg": d,
                         "limit_state": state.name,
                         "capacity_scale": math.nan if hi is None else hi,
                         "safe_scale": lo, "censored": hi is None, "scale_max": self.opts.scale_max,
                         "resurrection": hi is not None and last_safe > hi,
                         "last_safe_scale": last_safe, "n_trials": len(self.obs)})
        return rows


Evaluate = Callable[[Sequence[Trial]], list[dict[str, Any]]]


def run_search(configs: Iterable[tuple[str, int, float, float]], evaluate: Evaluate, opts: SearchOptions,
               dt: float, *, cache: Mapping[str, Mapping[str, Any]] | None = None,
               on_row: Callable[[dict[str, Any]], None] | None = None,
               on_config: Callable[[list[dict[str, Any]]], None] | None = None,
               on_round: Callable[[int, int], None] | None = None,
               ) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """Search every configuration in lockstep: each round tests one scale of every active one.

    The round's trials go to ``evaluate`` together (one batch for the lane kernel), so the batch is
    as wide as the number of configurations still searching.

    Args:
        configs: (motion, N, e_y, direction) tuples.
        evaluate: trials -> result rows (``runner.RESULT_COLUMNS``), in the trials' order.
        cache: finished rows by trial id (a resumed ``partial.csv``); used instead of running.
        on_row: called with every newly run row (the resume log).
        on_config: called with a configuration's capacity rows when its search ends.
        on_round: called after every round with (trials so far, their number plus an estimate of
            the trials still to come, :meth:`ConfigSearch.remaining`): the progress bar's total.

    Returns:
        (every trial row of the searches, in order of configuration then scale; the capacity rows).
    """
    cache = cache or {}
    searches = [ConfigSearch(c, opts, dt) for c in configs]
    active = list(searches)
    while active:
        batch: list[tuple[ConfigSearch, float, Trial]] = []
        still: list[ConfigSearch] = []
        for srch in active:
            while True:  # take cached results without waiting for a round
                s = srch.next_scale()
                if s is None:
                    break
                t = srch.trial(s)
                hit = cache.get(t.trial_id)
                if hit is None:
                    batch.append((srch, s, t))
                    break
                srch.observe(s, hit)
            if s is None:
                if on_config:
                    on_config(srch.capacities())
            else:
                still.append(srch)
        if batch:
            rows = evaluate([t for _, _, t in batch])
            for (srch, s, _t), row in zip(batch, rows):
                srch.observe(s, row)
                if on_row:
                    on_row(row)
        active = still
        if on_round:
            so_far = sum(len(x.obs) for x in searches)
            on_round(so_far, so_far + sum(x.remaining() for x in active))
    trial_rows = [r for srch in searches for _s, r in sorted(srch.obs.items())]
    caps = [c for srch in searches for c in srch.capacities()]
    return trial_rows, caps
