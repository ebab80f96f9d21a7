"""How far each claim is from being reproduced: a signed, normalised margin per check.

A check's margin is the distance of its metric from its rule's threshold, positive on the
side where the rule passes and normalised by the threshold's scale (:func:`threshold_scale`:
1 for a share, the half-width of a band, the threshold itself for a tolerance or a
ratio, a declared size for a threshold in metres or in the gain). The guards of the
check (``min_n``, ``min_coverage``) are margins too, and the check's margin is the worst
of them; a check that cannot be measured (a missing table or column, a NaN, a censored
value, nothing measured) has the margin :data:`FLOOR`. A claim's margin is the worst of
its deciding checks, so that ``margin > 0`` exactly when every deciding check passes:
when the claim is reproduced (:func:`bbstudy.claims.rules.judge`), a property the tests
hold on every claim.

The same specs (:data:`bbstudy.claims.specs.CLAIMS`) and thresholds (config ``claims``)
as the claims table: :func:`claim_margin` evaluates a spec's metrics on the tables and
turns each rule into a margin. The *cheap* claims are those with a check on the cheap
tables (:data:`CHEAP_TABLES`: the eigen grid, the default fixed points, the boundary
curves), not Monte Carlo: C2, C3, C5 and C6 are decided on them, and C7, decided by
Monte Carlo, has its boundary band there, a necessary condition (:func:`is_proxy`).

:func:`fast_measurements` computes the cheap checks' measurements from the arrays of a
:class:`bbstudy.studies.nearest.cheap.CheapGrid` without pandas (a search evaluates
thousands of configs); each equals its spec metric's measurement on the grid's tables
(``tests/studies/test_nearest.py``), and every answer of the search is judged again by
the specs themselves.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from bbstudy.claims.rules import RULE_KINDS, Check, ClaimSpec, Measurement, Rule
from bbstudy.claims.specs import BY_ID, CLAIMS

__all__ = [
    "CHEAP_TABLES",
    "FAST_METRICS",
    "FLOOR",
    "TIE",
    "cheap_checks",
    "cheap_claims",
    "check_margin",
    "claim_margin",
    "claim_margins",
    "fast_margins",
    "fast_measurements",
    "is_proxy",
    "measurement_margin",
    "rule_margin",
    "threshold_scale",
]

#: the tables a margin evaluation recomputes for each config (names of bbstudy.io.paths.OUTPUTS)
CHEAP_TABLES = ("eigen_sweep", "phase_plane_fixed_points", "boundary_curves")
#: the margin of a check that cannot be measured (and the lowest margin there is)
FLOOR = -10.0
#: the margin of an inclusive rule (``at_least``, ``at_most``, a band's ends) met with
#: equality: passing, by the least
TIE = 1e-9

#: threshold -> the size one unit of margin stands for, in the threshold's unit, where it
#: is neither a share (unit 1) nor relative (:data:`_RELATIVE`)
_SCALES = {
    "c2_min_amplitude_drop": 1e-3,  # [m] a millimetre of A* (the default point's drop is 0.7 mm)
    "c7_min_band": 1e-2,  # [-] a band of 0.01 in the gain
    "c8_simplified_gain": 0.1,  # [m] 10 cm of highest height
    "c8_matsuoka_gain": 0.1,
    "c8_partial_gain": 0.1,
    "c9_min_difference": 0.1,
}
#: thresholds whose margin is relative to themselves: tolerances, ratios and counts
_RELATIVE = (
    "c1_fixed_tolerance",
    "c1_separation_apex_tolerance",
    "c3_zero_tolerance",
    "c4_min_ratio",
    "c4_partial_ratio",
    "c4_min_studies",
    "min_grid_points",
)
#: thresholds that are shares or signed fractions: one unit of margin is 1
_UNIT = (
    "c2_min_share",
    "c2_partial_share",
    "c3_min_complex_share",
    "c3_partial_complex_share",
    "c5_min_share",
    "c5_partial_median",
    "c6_min_share",
    "c6_max_heavy_share",
    "c7_majority_share",
    "c7_partial_share",
    "min_converged_share",
)


def threshold_scale(name: str, value) -> float:
    """The size of one unit of margin for threshold ``name`` of value ``value``.

    A band (``c5_band``): its half-width; a relative threshold: its own size; a share:
    1; the others as declared. Raises ``KeyError`` for a threshold without a scale (a new
    threshold gets one here)."""
    if isinstance(value, Sequence) and not isinstance(value, str):
        low, high = (float(v) for v in value)
        return max(0.5 * (high - low), 1e-300)
    if name in _SCALES:
        return _SCALES[name]
    if name in _RELATIVE:
        return abs(float(value)) or 1.0
    if name in _UNIT:
        return 1.0
    raise KeyError(f"threshold {name!r} has no margin scale (bbstudy.claims.margins)")


def _signed(kind: str, x: float, t) -> float:
    """The signed distance of ``x`` from the rule's threshold, positive where it passes."""
    if kind in ("at_least", "above"):
        return x - t
    if kind in ("at_most", "below"):
        return t - x
    return min(x - t[0], t[1] - x)


def rule_margin(rule: Rule, x: float, th: Mapping) -> float:
    """The margin of ``x`` by ``rule`` (its pass threshold only; a partly rule earns no
    margin): positive exactly when the rule passes, :data:`TIE` for an inclusive rule
    met with equality, 0 for a strict rule met with equality (which fails). ``x`` may be
    infinite (an end of a one-sided measurement)."""
    t = th[rule.threshold]
    passes = RULE_KINDS[rule.kind][1](x, t)
    with np.errstate(all="ignore"):
        d = _signed(rule.kind, x, t) / threshold_scale(rule.threshold, t)
    if math.isnan(d):
        return FLOOR
    if passes and d <= 0:
        return TIE
    if not passes and d > 0:  # a value a rounding puts on the wrong side
        return -TIE
    return float(d)


def _guard(value: float, threshold: float, scale: float) -> float:
    """``value >= threshold`` as a margin (a guard: ``min_n``, ``min_coverage``)."""
    if not np.isfinite(value):
        return FLOOR
    d = (value - threshold) / scale
    return TIE if d == 0 else float(d)


def measurement_margin(check: Check, m: Measurement | None, th: Mapping) -> float:
    """The margin of a check from its measurement (None: its table is missing).

    As :func:`bbstudy.claims.rules.judge_check` decides: a measurement it cannot decide
    on (missing, censored, nothing measured, not a number) is :data:`FLOOR`; the guards
    ``min_n`` (relative) and ``min_coverage`` (a share) are margins; an interval over
    replicates passes only if all of it passes, and a one-sided bound only if everything
    beyond it passes, so the rule's margin is its worst over that range (the ends: every
    rule's margin is monotone or, for a band, concave in the value)."""
    if m is None or m.missing or m.censored or m.n == 0 or not np.isfinite(m.value):
        return FLOOR
    parts = []
    if check.min_n is not None:
        t = float(th[check.min_n])
        parts.append(_guard(float(m.n), t, threshold_scale(check.min_n, t)))
    if check.min_coverage is not None:
        parts.append(_guard(float(m.coverage), float(th[check.min_coverage]), 1.0))
    low = high = float(m.value)
    if m.has_interval:
        low, high = min(m.interval_low, low), max(m.interval_high, high)
    if m.bound == "lower":
        high = math.inf
    elif m.bound == "upper":
        low = -math.inf
    parts += [rule_margin(check.rule, low, th), rule_margin(check.rule, high, th)]
    return max(min(parts), FLOOR)


def check_margin(check: Check, tables: Mapping, th: Mapping, interval: Callable | None = None) -> float:
    """The margin of one check on the run's tables (by its spec metric)."""
    if any(tables.get(t) is None for t in check.tables):
        return FLOOR
    return measurement_margin(check, check.metric(tables, th, interval), th)


def _cheap(check: Check) -> bool:
    return not check.monte_carlo and set(check.tables) <= set(CHEAP_TABLES)


def is_proxy(spec: ClaimSpec) -> bool:
    """Whether the claim's cheap margin stands for it only in part: a deciding check is
    not cheap (Monte Carlo, or another table), so its margin is that of its cheap checks
    (C7: the boundary band, a necessary condition of a limit case)."""
    return not all(_cheap(c) for c in spec.deciding)


def cheap_checks(spec: ClaimSpec) -> tuple[Check, ...]:
    """The checks whose worst margin is the claim's margin on the cheap tables: its
    deciding checks when they are all cheap, else its cheap checks (:func:`is_proxy`)."""
    if not is_proxy(spec):
        return spec.deciding
    return tuple(c for c in spec.checks if _cheap(c))


def cheap_claims() -> tuple[str, ...]:
    """The claims with a margin on the cheap tables, in order (C2, C3, C5, C6, C7)."""
    return tuple(spec.id for spec in CLAIMS if cheap_checks(spec))


def claim_margin(
    spec: ClaimSpec,
    tables: Mapping,
    th: Mapping,
    interval: Callable | None = None,
    checks: Sequence[Check] | None = None,
) -> float:
    """The claim's margin: the worst of its deciding checks (``checks``: of those instead),
    positive exactly when it is reproduced. A claim without checks to judge: :data:`FLOOR`."""
    checks = spec.deciding if checks is None else checks
    return min((check_margin(c, tables, th, interval) for c in checks), default=FLOOR)


def claim_margins(tables: Mapping, th: Mapping, claims: Sequence[str] | None = None) -> dict[str, float]:
    """Each cheap claim's margin on the cheap tables (:func:`cheap_checks`), by its spec metrics."""
    return {c: claim_margin(BY_ID[c], tables, th, checks=cheap_checks(BY_ID[c])) for c in claims or cheap_claims()}


# ------------------------------------------------------------------ the fast path


def _paired(grid, values):
    """``values`` (G, 2, H, M) at the points converged at both stiffnesses: (low, high)."""
    both = np.broadcast_to((grid.converged[0] & grid.converged[1])[None], values[:, 0].shape)
    return values[:, 0][both], values[:, 1][both], both


def _points(grid) -> int:
    return len(grid.gains) * len(grid.heights) * len(grid.masses)


def _amplitude_drop(grid, th):
    low, high = grid.default_A
    return Measurement(float(low - high), n=1)


def _share_smaller_amplitude(grid, th):
    A = np.broadcast_to(grid.state[None, ..., 0], grid.spectral_radius.shape)
    low, high, _ = _paired(grid, A)
    return Measurement(
        float((high < low).mean()) if len(low) else math.nan, n=len(low), coverage=len(low) / _points(grid)
    )


def _converged_rows(grid):
    ok = np.broadcast_to(grid.converged[None], grid.spectral_radius.shape)
    return ok, int(ok.sum()), ok.size


def _zero_eigenvalue(grid, th):
    ok, n, total = _converged_rows(grid)
    smallest = grid.modulus[..., -1][ok]
    return Measurement(float(smallest.max()) if n else math.nan, n=n, coverage=n / total if total else math.nan)


def _complex_share(grid, th):
    ok, n, total = _converged_rows(grid)
    pair = (grid.labels[..., :-1] == "complex").sum(axis=-1) == 2
    return Measurement(float(pair[ok].mean()) if n else math.nan, n=n, coverage=n / total if total else math.nan)


def _ratios(grid):
    low, high, both = _paired(grid, grid.spectral_radius)
    with np.errstate(all="ignore"):
        return (high - low) / low, both


def _share(mask, r) -> float:
    return float(mask.mean()) if len(r) and not np.isnan(r).any() else math.nan


def _median_ratio(grid, th):
    r, _ = _ratios(grid)
    value = float(np.median(r)) if len(r) and not np.isnan(r).any() else math.nan
    return Measurement(value, n=len(r), coverage=len(r) / _points(grid))


def _share_in_band(grid, th):
    r, _ = _ratios(grid)
    lo, hi = th["c5_band"]
    return Measurement(_share((r >= lo) & (r <= hi), r), n=len(r), coverage=len(r) / _points(grid))


def _share_destabilised(light):
    def metric(grid, th):
        r, both = _ratios(grid)
        side = np.broadcast_to(((grid.masses < th["c6_mass_limit"]) == light)[None, None, :], both.shape)
        part = r[side[both]]
        points = int(side.sum())
        return Measurement(_share(part > 0, part), n=len(part), coverage=len(part) / points if points else math.nan)

    return metric


def _boundary_band(grid, th):
    if grid.gain_critical is None:
        return None
    gain, reason = grid.gain_critical, grid.band_reason
    ok, never = reason == "ok", reason == "never_stable"
    with np.errstate(all="ignore"):
        band = np.where(ok[1] & ok[0], gain[1] - gain[0], np.nan)
    band = np.where(never[0] & ok[1], gain[1], band)
    band = np.where(never[1] & ok[0], -gain[0], band)
    known = band[np.isfinite(band)]
    if not band.size:
        return Measurement(math.nan, n=0)
    return Measurement(float(known.max()) if known.size else math.nan, n=int(known.size))


#: (claim, check) -> its metric on a CheapGrid: ``metric(grid, thresholds) -> Measurement``
#: (None: the grid lacks its table), equal to the spec metric's on the grid's tables
FAST_METRICS: dict[tuple[str, str], Callable] = {
    ("C2", "default"): _amplitude_drop,
    ("C2", "grid"): _share_smaller_amplitude,
    ("C3", "zero"): _zero_eigenvalue,
    ("C3", "complex_pair"): _complex_share,
    ("C5", "median"): _median_ratio,
    ("C5", "band_share"): _share_in_band,
    ("C6", "light"): _share_destabilised(True),
    ("C6", "heavy"): _share_destabilised(False),
    ("C7", "band"): _boundary_band,
}


def fast_measurements(grid, th: Mapping, claims: Sequence[str] | None = None) -> dict[tuple[str, str], Measurement]:
    """The cheap checks' measurements of ``claims`` (default :func:`cheap_claims`) from a
    :class:`~bbstudy.studies.nearest.cheap.CheapGrid`, by :data:`FAST_METRICS`."""
    out = {}
    for claim in claims or cheap_claims():
        for check in cheap_checks(BY_ID[claim]):
            out[claim, check.name] = FAST_METRICS[claim, check.name](grid, th)
    return out


def fast_margins(grid, th: Mapping, claims: Sequence[str] | None = None) -> dict[str, float]:
    """Each cheap claim's margin from a CheapGrid: :func:`claim_margins` without pandas."""
    measured = fast_measurements(grid, th, claims)
    out: dict[str, float] = {}
    for (claim, name), m in measured.items():
        check = next(c for c in BY_ID[claim].checks if c.name == name)
        out[claim] = min(out.get(claim, math.inf), measurement_margin(check, m, th))
    return out
