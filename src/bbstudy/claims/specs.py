"""The claims of the paper as data: one :class:`~bbstudy.claims.rules.ClaimSpec` each.

Every metric is a short pure function of the run's tables (named as in
:data:`bbstudy.io.paths.OUTPUTS`) and returns a
:class:`~bbstudy.claims.rules.Measurement`; every threshold is named here and lives in
``config.yaml`` (section ``claims``). :data:`CLAIMS` is the one registry: the claims
table, ``claims.md``, the report and docs/results.md all render from it.
"""

from __future__ import annotations

import math
import re
from dataclasses import replace

import numpy as np
import pandas as pd

from bbstudy.analysis.uncertainty import wilson_interval
from bbstudy.claims.rules import (
    Check,
    ClaimSpec,
    Measurement,
    above,
    at_least,
    at_most,
    below,
    fmt,
    within_band,
)
from bbstudy.studies.sweep_tables import GRID, paired_at_stiffnesses, stiffness_ratio

NAN = math.nan


def _lacks(df, columns, name) -> str:
    gone = [c for c in columns if c not in df.columns]
    return f"table {name} lacks column(s) {', '.join(gone)}" if gone else ""


def _replicated(df, per_replicate, interval, note=""):
    """Mean and interval over the ``replicate`` column of ``per_replicate(group) -> (value, n)``.

    ``n`` is the smallest sample of a replicate; a replicate with a NaN value makes the
    mean NaN (never skipped).
    """
    results = [per_replicate(g) for _, g in df.groupby("replicate", sort=True)]
    if not results:
        return Measurement(NAN, n=0, note=note)
    values = np.array([v for v, _ in results], float)
    n = int(min(k for _, k in results))
    count = "1 replicate: no interval" if len(values) == 1 else f"{len(values)} replicate(s)"
    note = count + (f", {note}" if note else "")
    if len(values) == 1 or not np.isfinite(values).all():
        return Measurement(float(values.mean()), n=n, note=note)
    mean, low, high = interval(values)
    return Measurement(float(mean), float(low), float(high), n=n, note=note)


# --------------------------------------------------------------------- C1: Fig. 3


def _max_difference(contact_fixed, column):
    def metric(t, th, interval):
        d = t["fig3_differences"]
        if (why := _lacks(d, ["contact_end", column], "fig3_differences")) != "":
            return Measurement(NAN, missing=why)
        rows = d[(d.contact_end == "fixed") == contact_fixed][column]
        # a failed continuous bounce leaves NaN: it must not be skipped by max
        failed = int(rows.isna().sum())
        value = float(rows.max(skipna=False)) if len(rows) else NAN
        return Measurement(value, n=len(rows), note=f"{failed} run(s) with failed bounces" if failed else "")

    return metric


# ------------------------------------------------------------------- C2: Fig. 4


def _amplitude_drop(t, th, interval):
    fp = t["phase_plane_fixed_points"]
    if (why := _lacks(fp, ["stiffness_level", "A"], "phase_plane_fixed_points")) != "":
        return Measurement(NAN, missing=why)
    a = fp.groupby("stiffness_level").A.first()
    if not {"low", "high"} <= set(a.index):
        return Measurement(NAN, missing="the fixed points lack a stiffness level")
    return Measurement(
        float(a["low"] - a["high"]),
        n=1,
        note=f"A* {a['high'] * 1e3:.3f} mm (K_high) vs {a['low'] * 1e3:.3f} mm (K_low)",
    )


def _grid_points(sweep) -> int:
    """The declared grid's points in an eigen sweep (every point has a row at each
    stiffness, converged or not)."""
    return len(sweep[GRID].drop_duplicates())


def _coverage(sweep, rows) -> float:
    """Share of the grid's points of ``sweep`` that ``rows`` stand on (the points
    converged at both stiffnesses: ``paired_at_stiffnesses``, ``stiffness_ratio``)."""
    total = _grid_points(sweep)
    return len(rows) / total if total else NAN


def _share_smaller_amplitude(t, th, interval):
    sweep = t["eigen_sweep"]
    p = paired_at_stiffnesses(sweep, "A")
    return Measurement(float((p.high < p.low).mean()) if len(p) else NAN, n=len(p), coverage=_coverage(sweep, p))


# ------------------------------------------------------------------ C3: IV.A.1


def _eigenvalue_count(sweep):
    """The reduced map's size in the eigen table: 4, or 6 under ``racket.flight: persist``."""
    found = [re.fullmatch(r"ev(\d+)_(abs|label)", c) for c in sweep.columns]
    return 1 + max((int(m.group(1)) for m in found if m), default=3)


def _converged(sweep):
    """The converged rows of an eigen sweep and their share of all its rows."""
    ok = sweep[sweep.converged]
    return ok, (len(ok) / len(sweep) if len(sweep) else NAN)


def _zero_eigenvalue(t, th, interval):
    # "always": the largest over every converged point, so one that breaks it fails the check
    ok, coverage = _converged(t["eigen_sweep"])
    smallest = f"ev{_eigenvalue_count(ok) - 1}_abs"  # sorted by decreasing modulus
    return Measurement(float(ok[smallest].max(skipna=False)) if len(ok) else NAN, n=len(ok), coverage=coverage)


def _complex_share(t, th, interval):
    """One complex pair among the nonzero eigenvalues (with one real for the paper's 4x4
    map; with three under persist, whose map has six states)."""
    ok, coverage = _converged(t["eigen_sweep"])
    n = _eigenvalue_count(ok)
    pair = (ok[[f"ev{i}_label" for i in range(n - 1)]] == "complex").sum(axis=1) == 2
    note = "else three reals" if n == 4 else "else reals only, or two pairs"
    return Measurement(float(pair.mean()) if len(ok) else NAN, n=len(ok), note=note, coverage=coverage)


# ------------------------------------------------------------- C4: IV.A.2 Optuna


def _importance_ratios(imp):
    """importance(lambda) / importance(arm stiffness) per evaluator and study
    (``{evaluator: {study: ratio}}``); NaN where one is missing, NaN or the stiffness's
    is not positive (never inf)."""
    out: dict[str, dict[int, float]] = {}
    for (ev, study), g in imp.groupby(["evaluator", "study"], sort=True):
        s = g.groupby("parameter").importance.first()
        gain, stiff = float(s.get("gain", NAN)), float(s.get("arm_stiffness", NAN))
        ratio = gain / stiff if np.isfinite(gain) and np.isfinite(stiff) and stiff > 0 else NAN
        out.setdefault(ev, {})[int(study)] = ratio
    return out


def _importance_ratio(t, th, interval):
    """The primary evaluator's ratio per study: their mean, with the interval over the
    studies; ``n`` is the number of studies. A NaN ratio (or a study without the
    primary evaluator) makes the mean NaN, never skipped."""
    imp = t["sensitivity_importances"]
    if (why := _lacks(imp, ["study", "evaluator", "parameter", "importance"], "sensitivity_importances")) != "":
        return Measurement(NAN, missing=why)
    ratios = _importance_ratios(imp)
    primary = th["c4_evaluator"]
    studies = sorted(int(s) for s in imp.study.unique())
    values = np.array([ratios.get(primary, {}).get(s, NAN) for s in studies], float)

    def mean(ev):
        per = [ratios[ev].get(s, NAN) for s in studies]
        return float(np.mean(per)) if per else NAN

    others = ", ".join(f"{ev} {fmt(mean(ev))}" for ev in sorted(ratios) if ev != primary)
    note = f"{primary}, mean of {len(studies)} studies ({', '.join(fmt(v) for v in values)})" + (
        f"; robustness check, not deciding: {others} (mean over the studies)" if others else ""
    )
    if len(values) == 0 or not np.isfinite(values).all():
        return Measurement(NAN, n=len(values), note=note)
    if len(values) == 1:
        return Measurement(float(values[0]), n=1, note=note)
    value, low, high = interval(values)
    return Measurement(float(value), float(low), float(high), n=len(values), note=note)


# ----------------------------------------------------------- C5, C6: eigen grid


def _share(mask, r):
    """Share of ``mask`` over the points of ``r``; NaN when a ratio is NaN (never skipped)."""
    return float(mask.mean()) if len(r) and not r.isna().any() else NAN


def _median_ratio(t, th, interval):
    sweep = t["eigen_sweep"]
    r = stiffness_ratio(sweep).ratio
    return Measurement(
        float(r.median(skipna=False)) if len(r) else NAN,
        n=len(r),
        note=f"share smaller {fmt(_share(r < 0, r))}",
        coverage=_coverage(sweep, r),
    )


def _share_in_band(t, th, interval):
    sweep = t["eigen_sweep"]
    r = stiffness_ratio(sweep).ratio
    lo, hi = th["c5_band"]
    return Measurement(_share((r >= lo) & (r <= hi), r), n=len(r), coverage=_coverage(sweep, r))


def _share_destabilised(light):
    def metric(t, th, interval):
        sweep = t["eigen_sweep"]
        r = stiffness_ratio(sweep)
        part = r[(r.ball_mass < th["c6_mass_limit"]) == light].ratio
        side = sweep[(sweep.ball_mass < th["c6_mass_limit"]) == light]
        return Measurement(_share(part > 0, part), n=len(part), coverage=_coverage(side, part))

    return metric


# ------------------------------------------------------------------ C7: Fig. 6

LIMIT_CASE_COLUMNS = (
    "replicate",
    "settled_high",
    "settled_low",
    "returned_high",
    "diverged_low",
    "returned_high_lenient",
    "diverged_low_lenient",
)


#: a point of the limit-case grid (one start per point and replicate)
LIMIT_CASE_POINT = ["gain", "target_height", "ball_mass"]


def _limit_cases(t, th, interval):
    """The largest share of replicates with a strict limit case at one grid point: above
    one half, a majority of replicates shows it at that point; above 0, some replicate."""
    lc = t["limit_cases"]
    if (why := _lacks(lc, (*LIMIT_CASE_COLUMNS, *LIMIT_CASE_POINT), "limit_cases")) != "":
        return Measurement(NAN, missing=why)
    strict = lc.settled_high & lc.settled_low & lc.returned_high & lc.diverged_low
    lenient = lc.returned_high_lenient & lc.diverged_low_lenient
    replicates = int(lc.replicate.nunique())
    if not len(lc) or not replicates:
        return Measurement(NAN, n=0)
    share = lc.assign(strict=strict).groupby(LIMIT_CASE_POINT).strict.sum() / replicates
    cases, runs = int(strict.sum()), len(lc)
    low, high = wilson_interval(cases, runs, getattr(interval, "confidence", 0.95))
    count = "1 replicate: no interval" if replicates == 1 else f"{replicates} replicates"
    note = (
        f"{count}; strict cases in {cases} of {runs} (point, replicate) runs, rate {fmt(cases / runs)} "
        f"[{fmt(float(low))}, {fmt(float(high))}] (Wilson); {int((share > 0.5).sum())} point(s) with one in a "
        f"majority of replicates, {int((share > 0).sum())} in some; lenient cases {int(lenient.sum())}"
    )
    return Measurement(float(share.max()), n=len(share), note=note)


BOUNDARY_COLUMNS = ("curve", "reason", "stiffness_level", "parameter_value", "gain_critical", "base_target_height")


def boundary_band(curves):
    """``lambda_c(K_high) - lambda_c(K_low)`` per target height and ball mass of the
    boundary curves: where positive, gains between the two boundaries keep
    K_high stable and K_low not, the only place a limit case of C7 can sit.

    A mass where one arm is stable at no gain of the scan (``never_stable``) while the
    other has a boundary counts as a band of that boundary's width (the other arm's
    lambda_c taken as 0): positive when K_low is the one never stable. Any other pair
    without two boundaries has no band (NaN)."""
    m = curves[curves.curve == "ball_mass"]
    keys = ["base_target_height", "parameter_value"]
    gain = m.pivot(index=keys, columns="stiffness_level", values="gain_critical")  # noqa: PD010
    reason = m.pivot(index=keys, columns="stiffness_level", values="reason")  # noqa: PD010
    if not {"low", "high"} <= set(gain.columns):
        return pd.DataFrame(columns=[*keys, "band"])
    ok = reason == "ok"
    never = reason == "never_stable"
    band = (gain["high"] - gain["low"]).where(ok["high"] & ok["low"])
    band = band.where(~(never["low"] & ok["high"]), gain["high"])
    band = band.where(~(never["high"] & ok["low"]), -gain["low"])
    return band.rename("band").reset_index()


def _boundary_band(t, th, interval):
    curves = t["boundary_curves"]
    if (why := _lacks(curves, BOUNDARY_COLUMNS, "boundary_curves")) != "":
        return Measurement(NAN, missing=why)
    band = boundary_band(curves).band
    if not len(band):
        return Measurement(NAN, n=0)
    known = band.dropna()
    return Measurement(
        float(known.max()) if len(known) else NAN,
        n=len(known),
        note=(
            f"K_high's higher at {int((known > 0).sum())} of {len(band)} (height, mass) points, "
            f"{len(band) - len(known)} without a band"
        ),
    )


# --------------------------------------------------------------- C8, C9: Fig. 7-8

HIGHEST_COLUMNS = ("ball_mass", "stiffness_level", "definition", "replicate", "highest_height", "censored")


def _highest(t, name, th):
    """The highest-height table of one region definition, or why it cannot be read."""
    df = t[name]
    if (why := _lacks(df, HIGHEST_COLUMNS, name)) != "":
        return None, why
    df = df[(df.definition == th["region_definition"]) & df.stiffness_level.isin(["low", "high"])]
    return df.assign(ball_mass=df.ball_mass.round(12)), ""


def _stiffness_gain(name, *, within_grid=True):
    """Mean over ball masses of highest height(K_high) - highest height(K_low), per
    replicate. ``within_grid``: on the configured height grid, the paper's range (a
    region still succeeding at the grid's top counts as reaching the top); else on
    every height tried, the extension above the grid included (a region at the top of
    those is a bound in a direction the difference does not know: censored)."""
    height, censored = ("highest_in_grid", "censored_in_grid") if within_grid else ("highest_height", "censored")

    def metric(t, th, interval):
        df, why = _highest(t, name, th)
        if why:
            return Measurement(NAN, missing=why)
        if (why := _lacks(df, [height, censored], name)) != "":
            return Measurement(NAN, missing=why)
        # pivot, not pivot_table: it keeps a NaN height (never averaged away) and refuses duplicates
        wide = df.pivot(index=["replicate", "ball_mass"], columns="stiffness_level", values=[height, censored])  # noqa: PD010
        if not len(wide) or wide.columns.get_level_values(1).nunique() < 2:
            return Measurement(NAN, n=0)
        either = wide[censored]["low"].astype(bool) | wide[censored]["high"].astype(bool)
        gain = (wide[height]["high"] - wide[height]["low"]).rename("gain").reset_index()
        at_top = f"a region at the top of the {'grid' if within_grid else 'heights tried'} at {int(either.sum())}"
        note = f"{th['region_definition']}; {at_top} of {len(wide)} (mass, replicate) points"
        m = _replicated(gain, lambda g: (float(g.gain.mean(skipna=False)), len(g)), interval, note)
        if either.any() and not within_grid:
            return replace(m, censored=True)
        return m

    return metric


def _matsuoka_lower(level):
    """Mean over (mass, replicate) pairs of the simplified model's highest height within
    the grid (the paper's range) minus the Matsuoka loop's, at one stiffness. Within the
    grid a region at its top reaches the top, and one that succeeds nowhere reaches no
    more than the grid's lowest height; a pair at the top in both is a tie (0). Beyond the
    grid a pair where the simplified region alone is at the top, or the Matsuoka one alone
    succeeds nowhere, can only grow (in the claim's favour: a lower bound), and the
    opposite pairs only shrink (an upper bound): pairs of one kind make the mean that
    bound, both kinds none (the verdict then holds within the grid only)."""

    def metric(t, th, interval):
        s, why_s = _highest(t, "stability_highest", th)
        m, why_m = _highest(t, "matsuoka_highest", th)
        if why_s or why_m:
            return Measurement(NAN, missing=why_s or why_m)
        grid_columns = ["highest_in_grid", "lowest_in_grid", "censored_in_grid"]
        if (why := _lacks(s, grid_columns, "stability_highest")) or (
            why := _lacks(m, grid_columns, "matsuoka_highest")
        ):
            return Measurement(NAN, missing=why)
        keys = ["replicate", "ball_mass"]
        both = s[s.stiffness_level == level].merge(
            m[m.stiffness_level == level], on=keys, suffixes=("_s", "_m"), how="inner"
        )
        top_s, top_m = both.censored_in_grid_s.astype(bool), both.censored_in_grid_m.astype(bool)
        none_s, none_m = both.highest_in_grid_s.isna(), both.highest_in_grid_m.isna()
        h_s = both.highest_in_grid_s.where(~none_s, both.lowest_in_grid_s)
        h_m = both.highest_in_grid_m.where(~none_m, both.lowest_in_grid_m)
        # a tie: both at the top, or both with no success in a grid that has heights
        ties = (top_s & top_m) | (none_s & none_m & h_s.notna() & h_m.notna())
        favour = ((top_s & ~top_m) | (none_m & ~none_s)) & ~ties
        against = ((top_m & ~top_s) | (none_s & ~none_m)) & ~ties
        note = (
            f"{len(both)} (mass, replicate) pairs; beyond the grid only growing at {int(favour.sum())} (the "
            f"simplified region alone at the top, or the Matsuoka one succeeding nowhere), only shrinking at "
            f"{int(against.sum())}, ties at {int(ties.sum())}"
        )
        if not len(both):
            return Measurement(NAN, n=0, note=note)
        diff = both.assign(d=(h_s - h_m).where(~ties, 0.0))
        out = _replicated(diff, lambda g: (float(g.d.mean(skipna=False)), len(g)), interval, note)
        if favour.any() and against.any():
            return replace(out, note=f"{out.note}; beyond the grid undetermined (both kinds)")
        return replace(out, bound="lower" if favour.any() else "upper" if against.any() else "")

    return metric


# ------------------------------------------------------------------- the claims

_RULE_OF_ARM = (
    "with the paper's eq. (3) the ball stiffness barely depends on k_r (MODEL 2) and the arm damping "
    "c_r = 5 N s/m is assumed (MODEL 1), so the arm's stiffness hardly enters the 25 ms contact"
)

#: every claim of the paper, in order
CLAIMS: tuple[ClaimSpec, ...] = (
    ClaimSpec(
        "C1",
        "III.A.2, Fig. 3",
        "the discretized map and the continuous system agree (minor differences)",
        (
            Check(
                "fixed",
                "max |A_cont - A_map| with fixed contact, a verification of the code (the same model twice) [m]",
                _max_difference(True, "max_amplitude_difference"),
                at_most("c1_fixed_tolerance"),
                ("fig3_differences",),
            ),
            Check(
                "separation",
                "max |apex_cont - apex_map| with separation [m]",
                _max_difference(False, "max_apex_difference"),
                at_most("c1_separation_apex_tolerance"),
                ("fig3_differences",),
            ),
        ),
        explanation=(
            "the map ends every contact after exactly T_c while the continuous system ends it at separation "
            "(MODEL 4); the difference is that of the contact-end rule"
        ),
        figures="Fig. 3",
    ),
    ClaimSpec(
        "C2",
        "III.A.3, Fig. 4",
        "the equilibrium amplitude is smaller with higher stiffness",
        (
            Check(
                "default",
                "A*(K_low) - A*(K_high) at the default point [m]",
                _amplitude_drop,
                above("c2_min_amplitude_drop"),
                ("phase_plane_fixed_points",),
            ),
            Check(
                "grid",
                "share of the eigen grid with A*(K_high) < A*(K_low) [1]",
                _share_smaller_amplitude,
                at_least("c2_min_share", partly=at_least("c2_partial_share")),
                ("eigen_sweep",),
                min_n="min_grid_points",
                min_coverage="min_converged_share",
            ),
        ),
        partly_when=("default", "grid"),
        explanation="the amplitude needed depends on the ball stiffness rule (MODEL 2), which couples k_b to k_r",
        figures="Fig. 4",
    ),
    ClaimSpec(
        "C3",
        "IV.A.1",
        "one eigenvalue below 1e-15, a complex-conjugate pair and one real, always",
        (
            Check(
                "zero",
                "max |zero eigenvalue| over the eigen grid [1]",
                _zero_eigenvalue,
                at_most("c3_zero_tolerance"),
                ("eigen_sweep",),
                min_n="min_grid_points",
                min_coverage="min_converged_share",
            ),
            Check(
                "complex_pair",
                "share of fixed points with a complex pair [1]",
                _complex_share,
                at_least("c3_min_complex_share", partly=at_least("c3_partial_complex_share")),
                ("eigen_sweep",),
                min_n="min_grid_points",
                min_coverage="min_converged_share",
            ),
        ),
        partly_when=("zero",),
        explanation=(
            "for heavy balls or small gains the complex pair splits into two reals: the pair is a property of "
            "the grid's region, not of the model"
        ),
        figures="Fig. 5",
    ),
    ClaimSpec(
        "C4",
        "IV.A.2 (Optuna)",
        "lambda matters far more than stiffness for the largest eigenvalue",
        (
            Check(
                "importance_ratio",
                "importance(lambda) / importance(arm stiffness), Optuna's default evaluator (fANOVA), mean over "
                "the independent studies [1]",
                _importance_ratio,
                at_least("c4_min_ratio", partly=at_least("c4_partial_ratio")),
                ("sensitivity_importances",),
                min_n="c4_min_studies",
                monte_carlo=True,
            ),
        ),
        explanation=(
            "importances depend on the evaluator (fANOVA: what explains the variance; PED-ANOVA: what sets "
            "the best trials apart) and on the search ranges (config sensitivity.search_space; Q is assumed, "
            "MODEL 1)"
        ),
        what_if="C4",
        figures="sensitivity figures",
    ),
    ClaimSpec(
        "C5",
        "IV.A.2",
        "high stiffness makes the largest eigenvalue 5 to 15 % smaller than low stiffness",
        (
            Check(
                "median",
                "median of (rho_high - rho_low)/rho_low over the eigen grid [1]",
                _median_ratio,
                within_band("c5_band", partly=below("c5_partial_median")),
                ("eigen_sweep",),
                min_n="min_grid_points",
                min_coverage="min_converged_share",
            ),
            Check(
                "band_share",
                "share of the eigen grid inside c5_band [1]",
                _share_in_band,
                at_least("c5_min_share"),
                ("eigen_sweep",),
                min_n="min_grid_points",
                min_coverage="min_converged_share",
            ),
        ),
        partly_when=("median",),
        explanation=_RULE_OF_ARM,
        what_if="C5",
        figures="Fig. 5",
    ),
    ClaimSpec(
        "C6",
        "IV.A.2",
        "for ball masses below about 20 g, high stiffness is counterproductive: it destabilises",
        (
            Check(
                "light",
                "share of light-ball points (below c6_mass_limit) with rho_high > rho_low [1]",
                _share_destabilised(True),
                at_least("c6_min_share"),
                ("eigen_sweep",),
                min_n="min_grid_points",
                min_coverage="min_converged_share",
            ),
            Check(
                "heavy",
                "the same share for the heavier balls [1]",
                _share_destabilised(False),
                below("c6_max_heavy_share"),
                ("eigen_sweep",),
                min_n="min_grid_points",
                min_coverage="min_converged_share",
            ),
        ),
        partly_when=("light",),
        explanation=(
            "the sign of the stiffness effect follows the gain more than the ball mass (Fig. 5), which points "
            "at the ball stiffness rule and the assumed arm damping (MODEL 1-2)"
        ),
        what_if="C6",
        figures="Fig. 5",
    ),
    ClaimSpec(
        "C7",
        "IV.A.2, Fig. 6",
        (
            "limit cases exist where, after a mass perturbation at the 25th impact, "
            "K_high converges back and K_low diverges"
        ),
        (
            Check(
                "strict",
                "largest share of replicates, at one grid point, with a strict limit case: both arms settled "
                "before the perturbation, then K_high returns within tolerance and K_low diverges or is lost [1]",
                _limit_cases,
                above("c7_majority_share", partly=above("c7_partial_share")),
                ("limit_cases",),
                min_n="min_grid_points",
                monte_carlo=True,
            ),
            Check(
                "band",
                "largest lambda_c(K_high) - lambda_c(K_low) over the ball masses of the boundary curves: the "
                "widest band of gains where K_high is stable and K_low is not [-]",
                _boundary_band,
                above("c7_min_band"),
                ("boundary_curves",),
                decides=False,
            ),
        ),
        explanation=(
            "the stiffness hardly moves the perturbed system's stability boundary in lambda (C5), so limit "
            "cases can only exist in the narrow band of gains between the two boundaries, and only if K_high's "
            "boundary is the higher one"
        ),
        what_if="C7",
        figures="Fig. 6",
    ),
    ClaimSpec(
        "C8",
        "IV.B, Fig. 7-8",
        "high stiffness enlarges the stability region, by about 10 cm (Matsuoka) and over 30 cm (simplified)",
        (
            Check(
                "simplified",
                "mean over ball masses of highest height(K_high) - highest height(K_low) within the height "
                "grid (the paper's range), simplified [m]",
                _stiffness_gain("stability_highest"),
                at_least("c8_simplified_gain", partly=above("c8_partial_gain")),
                ("stability_highest",),
                min_n="min_grid_points",
                monte_carlo=True,
            ),
            Check(
                "matsuoka",
                "the same for the Matsuoka loop [m]",
                _stiffness_gain("matsuoka_highest"),
                at_least("c8_matsuoka_gain", partly=above("c8_partial_gain")),
                ("matsuoka_highest",),
                min_n="min_grid_points",
                monte_carlo=True,
            ),
            Check(
                "simplified_extension",
                "the simplified gain on every height tried, the extension above the grid included [m]",
                _stiffness_gain("stability_highest", within_grid=False),
                at_least("c8_simplified_gain", partly=above("c8_partial_gain")),
                ("stability_highest",),
                monte_carlo=True,
                decides=False,
            ),
        ),
        refuted_by_any_fail=True,
        explanation=(
            "within the height grid (the paper's range, where C8 is judged) both simplified regions reach "
            "its top at every mass, so the simplified model shows no gain there; above the grid "
            "(stability_region.extension, a diagnostic) the regions end where the random starts, whose "
            "amplitude starts.amplitude does not follow the target, leave the basin of a fixed amplitude that "
            "grows with the target, not at an energy limit: the model has none (MODEL 5) and its fixed point "
            "stays stable at every height (what-if below); the Matsuoka loop is calibrated at K_low only "
            "(MODEL 8; the reading matsuoka_per_stiffness calibrates each stiffness)"
        ),
        what_if="C8",
        figures="Fig. 7, Fig. 8",
    ),
    ClaimSpec(
        "C9",
        "IV.B",
        "the Matsuoka loop reaches lower target heights than the simplified model",
        (
            Check(
                "low",
                "mean highest height simplified - Matsuoka at K_low, same masses, both uncensored [m]",
                _matsuoka_lower("low"),
                above("c9_min_difference"),
                ("stability_highest", "matsuoka_highest"),
                min_n="min_grid_points",
                monte_carlo=True,
            ),
            Check(
                "high",
                "the same at K_high [m]",
                _matsuoka_lower("high"),
                above("c9_min_difference"),
                ("stability_highest", "matsuoka_highest"),
                min_n="min_grid_points",
                monte_carlo=True,
            ),
        ),
        partly_when=("low", "high"),
        explanation="the Matsuoka loop's calibration (MODEL 8) sets its usable height range",
        figures="Fig. 7-8",
    ),
)

#: the thresholds the what-if texts use (rule claims_what_ifs depends on these, not on the others)
WHAT_IF_THRESHOLDS = ("what_if", "c5_band", "c6_mass_limit")

#: the claims by id
BY_ID = {spec.id: spec for spec in CLAIMS}

#: every table a claim reads (names of :data:`bbstudy.io.paths.OUTPUTS`)
SOURCE_TABLES = tuple(dict.fromkeys(t for spec in CLAIMS for t in spec.tables))
