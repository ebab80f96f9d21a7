"""Declared verdict rules and the one engine that applies them.

A claim is a tuple of :class:`Check`: each measures one number from the run's tables
(:class:`Measurement`) and compares it with thresholds named in ``config.yaml``
(section ``claims``) by one :class:`Rule` of a small set of kinds. :func:`judge` turns
the checks of a :class:`ClaimSpec` into one verdict with its reason; nothing else
compares a metric with a threshold. Design notes: ``docs/design.md``, section
``bbstudy.claims.verdicts``.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from bbstudy.io.paths import OUTPUTS
from bbstudy.io.text import number

REPRODUCED, PARTLY, NOT_REPRODUCED = "reproduced", "partly", "not_reproduced"
INCONCLUSIVE, NOT_TESTABLE = "inconclusive", "not_testable"
VERDICTS = (REPRODUCED, PARTLY, NOT_REPRODUCED, INCONCLUSIVE, NOT_TESTABLE)
# the verdicts that disagree with the paper (and name the likely cause)
_DISAGREE = (PARTLY, NOT_REPRODUCED)

# what one check can say of its number, ordered from worst to best
FAIL, PART, PASS = 0, 1, 2
#: a one-sided measurement: none, the true value at least (lower) or at most (upper) it
BOUNDS = ("", "lower", "upper")
_LEVEL_NAMES = {FAIL: "fails", PART: "partly", PASS: "passes"}

#: rule kind -> (symbol, comparison of a value with the threshold's value)
RULE_KINDS: dict[str, tuple[str, Callable[[float, Any], bool]]] = {  # threshold: a number or a band (low, high)
    "at_least": (">=", lambda x, t: x >= t),
    "above": (">", lambda x, t: x > t),
    "at_most": ("<=", lambda x, t: x <= t),
    "below": ("<", lambda x, t: x < t),
    "within_band": ("in", lambda x, t: t[0] <= x <= t[1]),
}


#: a number for the claims text (``nan`` for a missing or non-finite one)
fmt = number


@dataclass(frozen=True)
class Measurement:
    """What a check's metric measured on the tables.

    ``value`` in the unit of the check; ``interval_low``/``interval_high`` the interval
    over Monte Carlo replicates (NaN when the metric is not Monte Carlo, or has one
    replicate); ``n`` the sample the value stands on (grid points, masses, runs);
    ``censored`` when the true value lies beyond what the grid can show, in a direction
    not known; ``bound`` when the value is exact within the grid and known to be one-sided
    beyond it: ``lower`` (the true value is at least ``value``) or ``upper`` (at most);
    ``coverage`` the share of the declared grid the
    value stands on (converged points; NaN where it does not apply); ``note`` more words
    on the number; ``missing`` why it could not be measured (a missing column).
    """

    value: float
    interval_low: float = math.nan
    interval_high: float = math.nan
    n: int = 0
    censored: bool = False
    note: str = ""
    missing: str = ""
    bound: str = ""
    coverage: float = math.nan

    def __post_init__(self):
        if self.bound not in BOUNDS:
            raise ValueError(f"bound {self.bound!r} is not one of {BOUNDS}")

    @property
    def has_interval(self) -> bool:
        return bool(np.isfinite(self.interval_low) and np.isfinite(self.interval_high))

    def text(self) -> str:
        out = ("at least " if self.bound == "lower" else "at most " if self.bound == "upper" else "") + fmt(self.value)
        if self.has_interval:
            out += f" [{fmt(self.interval_low)}, {fmt(self.interval_high)}]"
        out += f" (n = {self.n}"
        if np.isfinite(self.coverage):
            out += f", {fmt(self.coverage)} of the grid converged"
        out += ")"
        return out + (f", {self.note}" if self.note else "")


@dataclass(frozen=True)
class Rule:
    """``value <kind> claims[threshold]``, else ``partly`` (another rule), else fails."""

    kind: str
    threshold: str
    partly: Rule | None = None

    def __post_init__(self):
        if self.kind not in RULE_KINDS:
            raise ValueError(f"unknown rule kind {self.kind!r}; known: {', '.join(RULE_KINDS)}")

    def level(self, x: float, th: Mapping) -> int:
        if RULE_KINDS[self.kind][1](x, th[self.threshold]):
            return PASS
        if self.partly is not None and self.partly.level(x, th) == PASS:
            return PART
        return FAIL

    def levels(self) -> tuple[int, ...]:
        """Every level this rule can give."""
        return (FAIL, PART, PASS) if self.partly is not None else (FAIL, PASS)

    def levels_over(self, low: float, high: float, th: Mapping) -> tuple[int, ...]:
        """Every level the rule gives to some ``x`` in ``[low, high]`` (``high`` may be
        ``inf``, ``low`` ``-inf``): its levels change only at its thresholds, so the ends
        and each threshold inside, with its neighbours, are every case."""
        points = [low, high]
        for name in self.thresholds():
            for t in np.atleast_1d(np.asarray(th[name], float)):
                if low <= t <= high:
                    points += [t, np.nextafter(t, -np.inf), np.nextafter(t, np.inf)]
        return tuple(sorted({self.level(float(np.clip(x, low, high)), th) for x in points}))

    def thresholds(self) -> tuple[str, ...]:
        return (self.threshold, *(() if self.partly is None else self.partly.thresholds()))

    def describe(self) -> str:
        text = f"{RULE_KINDS[self.kind][0]} {self.threshold}"
        return text if self.partly is None else f"{text}, partly {self.partly.describe()}"


def at_least(threshold: str, partly: Rule | None = None) -> Rule:
    return Rule("at_least", threshold, partly)


def above(threshold: str, partly: Rule | None = None) -> Rule:
    return Rule("above", threshold, partly)


def at_most(threshold: str, partly: Rule | None = None) -> Rule:
    return Rule("at_most", threshold, partly)


def below(threshold: str, partly: Rule | None = None) -> Rule:
    return Rule("below", threshold, partly)


def within_band(threshold: str, partly: Rule | None = None) -> Rule:
    return Rule("within_band", threshold, partly)


#: a metric: (tables by name, the ``claims`` thresholds, interval over replicates) -> Measurement;
#: the interval is None where only the checks that are not Monte Carlo are measured (margins.py)
Metric = Callable[[Mapping, Mapping, Callable | None], Measurement]


@dataclass(frozen=True)
class Check:
    """One measured number of a claim and the rule that judges it.

    ``tables`` are the names (:data:`bbstudy.io.paths.OUTPUTS`) the metric reads;
    ``min_n`` names the threshold of the smallest sample it may decide on, and
    ``min_coverage`` that of the smallest share of the declared grid (the measurement's
    ``coverage``). A check that does not ``decide`` is a diagnostic: measured, judged and
    shown, never part of the verdict.
    """

    name: str
    description: str
    metric: Metric
    rule: Rule
    tables: tuple[str, ...]
    min_n: str | None = None
    monte_carlo: bool = False
    min_coverage: str | None = None
    decides: bool = True

    def thresholds(self) -> tuple[str, ...]:
        guards = tuple(g for g in (self.min_n, self.min_coverage) if g)
        return self.rule.thresholds() + guards


@dataclass(frozen=True)
class ClaimSpec:
    """One claim of the paper, declared: what it says, what measures it, how it is judged.

    Reproduced when every deciding check passes; not reproduced when one fails and
    ``refuted_by_any_fail``; else partly when a check is partly, or when one of
    ``partly_when`` passes; else not reproduced. ``explanation`` is the most likely
    reason when it is not reproduced; ``what_if`` names its what-if check.
    """

    id: str
    section: str
    statement: str
    checks: tuple[Check, ...]
    partly_when: tuple[str, ...] = ()
    explanation: str = ""
    what_if: str | None = None
    figures: str = ""
    refuted_by_any_fail: bool = False

    @property
    def deciding(self) -> tuple[Check, ...]:
        return tuple(c for c in self.checks if c.decides)

    @property
    def tables(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(t for c in self.checks for t in c.tables))

    @property
    def thresholds(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(t for c in self.checks for t in c.thresholds()))

    @property
    def metric(self) -> str:
        return "; ".join(f"{c.name}: {c.description}" for c in self.checks)

    def rule_text(self) -> str:
        rules = "; ".join(f"{c.name} {c.rule.describe()}" for c in self.deciding)
        partly = " or ".join(f"{n} passes" for n in self.partly_when)
        refuted = "not reproduced if one fails, " if self.refuted_by_any_fail else ""
        diagnostics = ", ".join(c.name for c in self.checks if not c.decides)
        return (
            f"{rules}; reproduced if every check passes, {refuted}partly if one is partly"
            + (f" or {partly}" if partly else "")
            + "; inconclusive if an interval straddles a threshold"
            + (f"; diagnostic, not deciding: {diagnostics}" if diagnostics else "")
        )

    def combine(self, levels: Mapping[str, int]) -> str:
        """The verdict from the levels of the deciding checks, by name."""
        if all(v == PASS for v in levels.values()):
            return REPRODUCED
        if self.refuted_by_any_fail and any(v == FAIL for v in levels.values()):
            return NOT_REPRODUCED
        if any(v == PART for v in levels.values()) or any(levels[n] == PASS for n in self.partly_when):
            return PARTLY
        return NOT_REPRODUCED


@dataclass(frozen=True)
class Outcome:
    """What :func:`judge` found for one check: its possible levels and why."""

    measurement: Measurement | None
    levels: tuple[int, ...]
    status: str  # "decided", INCONCLUSIVE or NOT_TESTABLE
    why: str


def judge_check(check: Check, tables: Mapping, th: Mapping, interval: Callable | None) -> Outcome:
    """One check: not testable (missing, NaN, censored, too small, too little of its grid
    converged), inconclusive (its interval straddles a threshold) or decided (a bound
    says whether the level holds beyond the grid too)."""
    every = check.rule.levels()
    absent = [t for t in check.tables if tables.get(t) is None]
    if absent:
        return Outcome(None, every, NOT_TESTABLE, f"no table {' or '.join(absent)} in this run")
    m = check.metric(tables, th, interval)
    if m.missing:
        return Outcome(m, every, NOT_TESTABLE, m.missing)
    if m.censored:
        return Outcome(m, every, NOT_TESTABLE, f"{m.text()}: censored (the true value lies beyond the grid)")
    if m.n == 0:
        return Outcome(m, every, NOT_TESTABLE, f"{m.text()}: nothing to measure")
    if not np.isfinite(m.value):
        return Outcome(m, every, NOT_TESTABLE, f"{m.text()}: the metric is not a number")
    if check.min_n is not None and m.n < th[check.min_n]:
        return Outcome(m, every, NOT_TESTABLE, f"{m.text()}: n below {check.min_n} = {fmt(th[check.min_n])}")
    if check.min_coverage is not None and not m.coverage >= th[check.min_coverage]:
        return Outcome(
            m, every, NOT_TESTABLE, f"{m.text()}: below {check.min_coverage} = {fmt(th[check.min_coverage])}"
        )
    level = check.rule.level(m.value, th)
    rule = f"{check.rule.describe()} ({_threshold_values(check.rule.thresholds(), th)})"
    low, high = m.value, m.value
    if m.has_interval:
        low, high = min(m.interval_low, m.value), max(m.interval_high, m.value)
        span = check.rule.levels_over(low, high, th)
        if len(span) > 1:
            return Outcome(m, span, INCONCLUSIVE, f"{m.text()}: the interval straddles {rule}")
    if m.bound:
        # exact within the grid; beyond it the true value lies on the bound's side: the
        # verdict holds beyond the grid when every value there gives the same level
        low, high = (low, np.inf) if m.bound == "lower" else (-np.inf, high)
        beyond = (
            "whatever lies beyond the grid"
            if len(check.rule.levels_over(low, high, th)) == 1
            else ("within the grid (beyond it the bound does not decide)")
        )
        return Outcome(m, (level,), "decided", f"{m.text()} {_LEVEL_NAMES[level]} {rule} {beyond}")
    return Outcome(m, (level,), "decided", f"{m.text()} {_LEVEL_NAMES[level]} {rule}")


def _threshold_values(names, th) -> str:
    return ", ".join(f"{n} = {fmt(th[n])}" for n in names)


def judge(spec: ClaimSpec, tables: Mapping, th: Mapping, interval: Callable | None) -> dict:
    """The verdict of one claim and every field of its row in the claims table.

    A check that cannot decide (not testable, or inconclusive) takes every level it
    could have: the claim's verdict is the one they all give, else ``not_testable``
    (when a check is not testable) or ``inconclusive``. A missing input can therefore
    never give ``reproduced``. Diagnostic checks are judged and shown in the reason,
    and never move the verdict.
    """
    outcomes = {c.name: judge_check(c, tables, th, interval) for c in spec.checks}
    deciding = {c.name: outcomes[c.name] for c in spec.deciding}
    verdicts = {
        spec.combine(dict(zip(deciding, combo, strict=True)))
        for combo in itertools.product(*(o.levels for o in deciding.values()))
    }
    undecided = [o.status for o in deciding.values() if o.status != "decided"]
    undecided_verdict = NOT_TESTABLE if NOT_TESTABLE in undecided else INCONCLUSIVE
    verdict = verdicts.pop() if len(verdicts) == 1 else undecided_verdict
    reason = "; ".join(f"{name}{'' if name in deciding else ' (diagnostic)'}: {o.why}" for name, o in outcomes.items())
    if undecided and verdict not in (NOT_TESTABLE, INCONCLUSIVE):
        reason += f"; {verdict} whatever the undecided check(s) would give"
    primary = next(
        (o.measurement for o in deciding.values() if o.measurement is not None and o.measurement.has_interval),
        None,
    )
    return {
        "claim": spec.id,
        "section": spec.section,
        "statement": spec.statement,
        "metric": spec.metric,
        "value": "; ".join(f"{n}: {o.measurement.text() if o.measurement else 'nan'}" for n, o in outcomes.items()),
        "interval_low": primary.interval_low if primary else math.nan,
        "interval_high": primary.interval_high if primary else math.nan,
        "verdict": verdict,
        "rule": spec.rule_text(),
        "thresholds": _threshold_values(spec.thresholds, th),
        "reason": reason + (f". Likely cause: {spec.explanation}" if verdict in _DISAGREE and spec.explanation else ""),
        "source": ", ".join(OUTPUTS[t] for t in spec.tables) + (f", {spec.figures}" if spec.figures else ""),
        "what_if": "",
    }
