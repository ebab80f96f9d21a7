"""Mutation tests of the declared claim rules: fast, synthetic tables, no DAG.

For every claim and every threshold of its deciding rules, a table just inside and one
just outside flip the verdict; a missing table, a NaN metric, a censored region, a too
small sample and a grid that did not converge give ``not_testable``; an interval across a
threshold gives ``inconclusive``; a one-sided bound decides only when every value beyond
it gives the same verdict; a diagnostic never moves a verdict.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

from bbstudy.analysis.uncertainty import replicate_interval
from bbstudy.claims.evaluate import COLUMNS, evaluate_claims
from bbstudy.claims.rules import (
    INCONCLUSIVE,
    NOT_REPRODUCED,
    NOT_TESTABLE,
    PARTLY,
    REPRODUCED,
    VERDICTS,
    Rule,
    judge,
)
from bbstudy.claims.specs import BY_ID, CLAIMS
from bbstudy.config import merge_config

N = 1000  # grid points of the synthetic eigen sweeps: shares move in steps of 1e-3


@pytest.fixture(scope="module")
def cfg(default_config):
    return default_config


@pytest.fixture(scope="module")
def th(cfg):
    return cfg["claims"]


def interval(values):
    return replicate_interval(values, 0.95)


def verdict(claim, tables, th):
    return judge(BY_ID[claim], tables, th, interval)


# ------------------------------------------------------------------ table makers


def differences(fixed=0.0, separation=0.0):
    return {
        "fig3_differences": pd.DataFrame(
            {
                "contact_end": ["fixed", "separation"],
                "max_amplitude_difference": [fixed, 1e-3],
                "max_apex_difference": [0.0, separation],
            }
        )
    }


def sweep(ratios=None, smaller=None, complex_share=1.0, zero=1e-15, masses=None, converged=1.0):
    """An eigen sweep of N points per stiffness: ``ratios`` (rho_high - rho_low)/rho_low per
    point, the share ``smaller`` of A*(K_high) < A*(K_low), the share with a complex pair,
    the share ``converged`` of the points whose fixed point converged (the last ones fail)."""
    masses = np.linspace(0.005, 0.2, N) if masses is None else masses
    ratios = np.full(N, -0.1) if ratios is None else np.asarray(ratios, float)
    k_small = N if smaller is None else round(smaller * N)
    k_complex = round(complex_share * N)
    idx = np.arange(N)
    ok = idx < round(converged * N)
    base = {"ball_mass": masses, "gain": 0.1, "target_height": 0.5, "converged": ok, "ev3_abs": zero}
    pair = idx < k_complex
    labels = {
        "ev0_label": np.where(pair, "complex", "real"),
        "ev1_label": np.where(pair, "complex", "real"),
        "ev2_label": "real",
    }
    low = pd.DataFrame({**base, **labels, "stiffness_level": "low", "A": 0.06, "spectral_radius": 0.5})
    high = pd.DataFrame(
        {
            **base,
            **labels,
            "stiffness_level": "high",
            "A": np.where(idx < k_small, 0.059, 0.061),
            "spectral_radius": 0.5 * (1 + ratios),
        }
    )
    return pd.concat([low, high], ignore_index=True)


def fixed_points(drop=1e-3):
    return pd.DataFrame({"stiffness_level": ["low", "high"], "A": [0.06, 0.06 - drop]})


def c2(drop=1e-3, smaller=1.0):
    return {"phase_plane_fixed_points": fixed_points(drop), "eigen_sweep": sweep(smaller=smaller)}


def c3(zero=1e-15, share=1.0):
    return {"eigen_sweep": sweep(zero=zero, complex_share=share)}


def importances(ratio, evaluator="fanova", studies=8, ped_anova=1.5):
    """The importance table of ``studies`` independent studies: ``ratio`` (one number:
    every study's; a sequence: one per study) for ``evaluator``, ``ped_anova`` for PED-ANOVA.

    8 studies by default (at least claims.c4_min_studies): the mean of 8 equal ratios is
    that ratio exactly (numpy's pairwise sum), so equal ratios give a zero-width interval
    and a threshold at the value flips the verdict exactly, without a rounding spread.
    """
    ratios = np.broadcast_to(np.asarray(ratio, float), (studies,)) if np.ndim(ratio) == 0 else np.asarray(ratio)
    peds = np.broadcast_to(np.asarray(ped_anova, float), ratios.shape)
    rows = []
    for study, (r, ped) in enumerate(zip(ratios, peds, strict=True)):
        for ev, q in ((evaluator, r), ("ped_anova", ped)):
            rows += [(study, ev, "gain", q / (1 + q)), (study, ev, "arm_stiffness", 1 / (1 + q))]
    imp = pd.DataFrame(rows, columns=["study", "evaluator", "parameter", "importance"])
    return {"sensitivity_importances": imp.assign(n_complete=200)}


def c5(values):
    return {"eigen_sweep": sweep(ratios=values)}


def c5_share(share):
    """A share ``share`` inside the band, the rest half below and half above it: the
    median stays inside."""
    k = round(share * N)
    idx = np.arange(N)
    return c5(np.where(idx < k, -0.1, np.where(idx % 2 == 0, -0.2, -0.01)))


def c6(light=1.0, heavy=0.0):
    half = N // 2
    masses = np.r_[np.linspace(0.005, 0.019, half), np.linspace(0.021, 0.2, N - half)]
    idx = np.arange(half)
    r_light = np.where(idx < round(light * half), 0.01, -0.01)
    r_heavy = np.where(idx < round(heavy * half), 0.01, -0.01)
    return {"eigen_sweep": sweep(ratios=np.r_[r_light, r_heavy], masses=masses)}


def boundary_curves(band=0.01, masses=20):
    """Boundary curves (issue 17) with lambda_c(K_high) - lambda_c(K_low) = ``band`` at every mass."""
    m = np.linspace(0.01, 0.3, masses)
    low = 0.1 + 0.5 * m
    frames = [
        pd.DataFrame(
            {
                "curve": "ball_mass",
                "reason": "ok",
                "stiffness_level": level,
                "parameter_value": m,
                "gain_critical": gains,
                "base_target_height": 0.5,
            }
        )
        for level, gains in (("low", low), ("high", low + band))
    ]
    return pd.concat(frames, ignore_index=True)


def limit_cases(per_replicate=(1, 1, 0), points=20, settled=True, lenient=3, band=0.01):
    """A limit-case grid of ``points`` points, one run per point and replicate; replicate
    ``r`` has a strict case at its first ``per_replicate[r]`` points."""
    frames = []
    for rep, k in enumerate(per_replicate):
        hit = np.arange(points) < k
        frames.append(
            pd.DataFrame(
                {
                    "gain": np.linspace(0.05, 0.2, points),
                    "target_height": 0.5,
                    "ball_mass": 0.05,
                    "replicate": rep,
                    "settled_high": settled,
                    "settled_low": True,
                    "returned_high": hit,
                    "diverged_low": hit,
                    "returned_high_lenient": np.arange(points) < lenient,
                    "diverged_low_lenient": np.arange(points) < lenient,
                }
            )
        )
    return {"limit_cases": pd.concat(frames, ignore_index=True), "boundary_curves": boundary_curves(band)}


def highest(gain_per_replicate, base=1.0, masses=5, censored_low=False, censored_high=False, beyond=0.0):
    """A highest-height table: K_low at ``base``, K_high ``gain`` higher, per replicate,
    within the grid (``highest_in_grid``); ``censored_*``: that stiffness at the grid's
    top. On every height tried (``highest_height``) K_high reaches ``beyond`` higher still."""
    rows = []
    for rep, gain in enumerate(gain_per_replicate):
        for m in np.linspace(0.02, 0.2, masses):
            for definition in ("paper", "robust"):
                rows.append((m, "low", definition, rep, base, censored_low, base, censored_low))
                rows.append((m, "high", definition, rep, base + gain + beyond, False, base + gain, censored_high))
    columns = ["ball_mass", "stiffness_level", "definition", "replicate", "highest_height", "censored"]
    table = pd.DataFrame(rows, columns=[*columns, "highest_in_grid", "censored_in_grid"])
    return table.assign(lowest_in_grid=0.1)


def c8(simplified=(0.4, 0.4), matsuoka=(0.1, 0.1), **kw):
    return {"stability_highest": highest(simplified, **kw), "matsuoka_highest": highest(matsuoka, base=0.5)}


def c9(low=(0.5, 0.5), high=(0.5, 0.5), censored=False):
    """Simplified at 2 m; the Matsuoka loop ``low``/``high`` below it per replicate, within
    the grid; ``censored``: the simplified regions at the grid's top."""
    s = highest([0.0] * len(low), base=2.0)
    m = highest([0.0] * len(low), base=2.0)
    for rep, (dl, dh) in enumerate(zip(low, high, strict=True)):
        for level, d in (("low", dl), ("high", dh)):
            m.loc[(m.replicate == rep) & (m.stiffness_level == level), ["highest_height", "highest_in_grid"]] = 2.0 - d
    s["censored_in_grid"] = censored
    return {"stability_highest": s, "matsuoka_highest": m}


# ----------------------------------------------- each threshold flips the verdict

#: claim, threshold -> (tables just inside, just outside, verdict inside, verdict outside)
FLIPS = {
    ("C1", "c1_fixed_tolerance"): (differences(fixed=1e-7), differences(fixed=1.01e-7), REPRODUCED, NOT_REPRODUCED),
    ("C1", "c1_separation_apex_tolerance"): (
        differences(separation=0.02),
        differences(separation=0.0201),
        REPRODUCED,
        NOT_REPRODUCED,  # the fixed-contact check verifies the code: it cannot earn partly alone
    ),
    ("C2", "c2_min_amplitude_drop"): (c2(drop=1e-6, smaller=0.0), c2(drop=0.0, smaller=0.0), PARTLY, NOT_REPRODUCED),
    ("C2", "c2_min_share"): (c2(smaller=0.9), c2(smaller=0.899), REPRODUCED, PARTLY),
    ("C2", "c2_partial_share"): (c2(drop=-1e-3, smaller=0.5), c2(drop=-1e-3, smaller=0.499), PARTLY, NOT_REPRODUCED),
    ("C3", "c3_zero_tolerance"): (c3(zero=1e-12), c3(zero=1.01e-12), REPRODUCED, NOT_REPRODUCED),
    ("C3", "c3_min_complex_share"): (c3(share=1.0), c3(share=0.999), REPRODUCED, PARTLY),
    ("C3", "c3_partial_complex_share"): (
        c3(zero=1e-9, share=0.5),
        c3(zero=1e-9, share=0.499),
        PARTLY,
        NOT_REPRODUCED,
    ),
    ("C4", "c4_min_ratio"): (importances(10.0), importances(9.99), REPRODUCED, PARTLY),
    ("C4", "c4_partial_ratio"): (importances(2.0), importances(1.99), PARTLY, NOT_REPRODUCED),
    ("C5", "c5_band"): (c5(np.full(N, -0.05)), c5(np.full(N, -0.0499)), REPRODUCED, PARTLY),
    ("C5", "c5_partial_median"): (c5(np.full(N, -1e-4)), c5(np.full(N, 1e-4)), PARTLY, NOT_REPRODUCED),
    ("C5", "c5_min_share"): (c5_share(0.5), c5_share(0.499), REPRODUCED, PARTLY),
    ("C6", "c6_min_share"): (c6(light=0.5), c6(light=0.498), REPRODUCED, NOT_REPRODUCED),
    ("C6", "c6_max_heavy_share"): (c6(heavy=0.498), c6(heavy=0.5), REPRODUCED, PARTLY),
    # a strict case at one point in 2 of 3 replicates (a majority), in 1 of 2 (not a majority)
    ("C7", "c7_majority_share"): (limit_cases((1, 1, 0)), limit_cases((1, 0)), REPRODUCED, PARTLY),
    ("C7", "c7_partial_share"): (limit_cases((1, 0, 0)), limit_cases((0, 0, 0)), PARTLY, NOT_REPRODUCED),
    ("C8", "c8_simplified_gain"): (c8(simplified=(0.3, 0.3)), c8(simplified=(0.29, 0.29)), REPRODUCED, PARTLY),
    ("C8", "c8_matsuoka_gain"): (c8(matsuoka=(0.05, 0.05)), c8(matsuoka=(0.049, 0.049)), REPRODUCED, PARTLY),
    ("C8", "c8_partial_gain"): (
        c8(simplified=(0.01, 0.01), matsuoka=(0.01, 0.01)),
        c8(simplified=(0.0, 0.0), matsuoka=(0.0, 0.0)),
        PARTLY,
        NOT_REPRODUCED,
    ),
    ("C9", "c9_min_difference"): (c9(low=(0.01, 0.01)), c9(low=(0.0, 0.0)), REPRODUCED, PARTLY),
}


def _rule_thresholds(spec):
    return {t for c in spec.deciding for t in c.rule.thresholds()}


@pytest.mark.parametrize("spec", CLAIMS, ids=lambda s: s.id)
def test_every_rule_threshold_has_a_flip_case(spec):
    assert _rule_thresholds(spec) == {t for (claim, t) in FLIPS if claim == spec.id}


@pytest.mark.parametrize("key", sorted(FLIPS), ids=lambda k: f"{k[0]}-{k[1]}")
def test_just_inside_and_just_outside_a_threshold_flip_the_verdict(key, th):
    inside, outside, want_in, want_out = FLIPS[key]
    got_in, got_out = verdict(key[0], inside, th), verdict(key[0], outside, th)
    assert (got_in["verdict"], got_out["verdict"]) == (want_in, want_out), (got_in["reason"], got_out["reason"])
    assert key[1] in got_in["thresholds"] and key[1] in got_in["rule"]


@pytest.mark.parametrize("key", sorted(FLIPS), ids=lambda k: f"{k[0]}-{k[1]}")
def test_the_flip_follows_the_threshold_in_the_config(key, th):
    """Moving the threshold to the outside value moves the verdict with it."""
    _, outside, want_in, _ = FLIPS[key]
    name = key[1]
    check, rule = next((c, r) for c in BY_ID[key[0]].deciding for r in _chain(c.rule) if r.threshold == name)
    x = check.metric(outside, th, interval).value
    tiny = 1e-9 * max(abs(x), 1.0)
    moved = dict(th)
    if rule.kind == "within_band":
        moved[name] = [min(th[name][0], x), max(th[name][1], x)]
    else:
        moved[name] = {"at_least": x, "at_most": x, "above": x - tiny, "below": x + tiny}[rule.kind]
    assert verdict(key[0], outside, moved)["verdict"] == want_in


def _chain(rule: Rule):
    while rule is not None:
        yield rule
        rule = rule.partly


#: claim -> tables on which every check passes
PASSING = {
    "C1": differences(),
    "C2": c2(),
    "C3": c3(),
    "C4": importances(20.0),
    "C5": c5(np.full(N, -0.1)),
    "C6": c6(),
    "C7": limit_cases(),
    "C8": c8(),
    "C9": c9(),
}

#: claim -> (table, column) whose NaN makes a metric NaN
NAN_COLUMN = {
    "C1": ("fig3_differences", "max_amplitude_difference"),
    "C2": ("phase_plane_fixed_points", "A"),
    "C3": ("eigen_sweep", "ev3_abs"),
    "C4": ("sensitivity_importances", "importance"),
    "C5": ("eigen_sweep", "spectral_radius"),
    "C6": ("eigen_sweep", "spectral_radius"),
    "C8": ("stability_highest", "highest_in_grid"),
}


@pytest.mark.parametrize("spec", CLAIMS, ids=lambda s: s.id)
def test_passing_tables_reproduce(spec, th):
    row = verdict(spec.id, PASSING[spec.id], th)
    assert row["verdict"] == REPRODUCED, row["reason"]


@pytest.mark.parametrize(
    ("claim", "table"),
    [(s.id, t) for s in CLAIMS for t in dict.fromkeys(t for c in s.deciding for t in c.tables)],
    ids=str,
)
def test_a_missing_table_is_not_testable(claim, table, th):
    tables = {k: v for k, v in PASSING[claim].items() if k != table}
    row = verdict(claim, tables, th)
    assert row["verdict"] == NOT_TESTABLE and table in row["reason"]


@pytest.mark.parametrize("claim", sorted(NAN_COLUMN))
def test_a_nan_metric_is_not_testable(claim, th):
    name, column = NAN_COLUMN[claim]
    tables = {k: v.copy() for k, v in PASSING[claim].items()}
    tables[name][column] = np.nan
    row = verdict(claim, tables, th)
    assert row["verdict"] == NOT_TESTABLE, row["reason"]
    assert "not a number" in row["reason"] or "censored" in row["reason"] or "n below" in row["reason"]


def test_c4_nan_or_zero_stiffness_importance_is_not_testable_never_inf(th):
    imp = importances(20.0)["sensitivity_importances"]
    for value in (np.nan, 0.0):
        edited = imp.copy()
        edited.loc[(edited.evaluator == "fanova") & (edited.parameter == "arm_stiffness"), "importance"] = value
        assert verdict("C4", {"sensitivity_importances": edited}, th)["verdict"] == NOT_TESTABLE
    gone = imp[~((imp.evaluator == "fanova") & (imp.parameter == "arm_stiffness"))]
    assert verdict("C4", {"sensitivity_importances": gone}, th)["verdict"] == NOT_TESTABLE


def test_c4_decides_on_fanova_and_reports_ped_anova(th):
    row = verdict("C4", importances(20.0), th)
    assert row["verdict"] == REPRODUCED and "ped_anova 1.5" in row["value"]
    # PED-ANOVA's mean over the studies is in the note, and does not decide
    row = verdict("C4", importances(20.0, studies=5, ped_anova=(0.5, 1.0, 1.5, 2.0, 2.5)), th)
    assert row["verdict"] == REPRODUCED and "robustness check, not deciding: ped_anova 1.5 (mean" in row["value"]
    imp = importances(20.0)["sensitivity_importances"]
    ped = imp[imp.evaluator == "ped_anova"]  # fanova absent: the primary metric is missing
    assert verdict("C4", {"sensitivity_importances": ped}, th)["verdict"] == NOT_TESTABLE


def test_c1_failed_bounces_are_never_skipped(th):
    d = differences()["fig3_differences"]
    d = pd.concat([d, d.iloc[[1]].assign(max_apex_difference=np.nan)], ignore_index=True)
    row = verdict("C1", {"fig3_differences": d}, th)
    assert row["verdict"] == NOT_TESTABLE and "failed bounces" in row["reason"]


def test_c2_without_the_eigen_sweep_is_not_testable(th):
    row = verdict("C2", {"phase_plane_fixed_points": fixed_points()}, th)
    assert row["verdict"] == NOT_TESTABLE and "grid: no table eigen_sweep" in row["reason"]


# ---------------------------------------------------- censored and small samples


def test_c1_the_fixed_contact_check_alone_earns_nothing(th):
    """The fixed-contact check compares the model with itself (code verification): with
    the separation check failing the claim is not reproduced, never partly."""
    row = verdict("C1", differences(fixed=0.0, separation=1.0), th)
    assert row["verdict"] == NOT_REPRODUCED, row["reason"]


def test_c8_is_judged_within_the_grid_and_the_extension_is_a_diagnostic(th):
    # both regions at the grid's top: no gain within the paper's range, whatever lies above
    tables = c8(simplified=(0.0, 0.0), censored_low=True, censored_high=True)
    tables["stability_highest"] = highest((0.0, 0.0), censored_low=True, censored_high=True, beyond=3.0)
    row = verdict("C8", tables, th)
    assert row["verdict"] == NOT_REPRODUCED, row["reason"]
    assert "simplified_extension (diagnostic): 3 " in row["reason"] and "passes" in row["reason"]


@pytest.mark.parametrize("side", ["censored_low", "censored_high"])
def test_c8_a_region_at_the_grid_top_counts_as_reaching_it(side, th):
    row = verdict("C8", c8(simplified=(0.4, 0.4), **{side: True}), th)
    assert row["verdict"] == REPRODUCED, row["reason"]
    assert "a region at the top of the grid at 10 of 10" in row["reason"]


def test_c8_one_failing_half_refutes_the_claim(th):
    """Either gain's interval wholly at or below 0 makes C8 not reproduced (the other
    half passing does not make it partly)."""
    row = verdict("C8", c8(simplified=(0.4, 0.4), matsuoka=(-0.12, -0.13)), th)
    assert row["verdict"] == NOT_REPRODUCED, row["reason"]
    # a half that is partly (positive, below its threshold) leaves it partly
    assert verdict("C8", c8(simplified=(0.4, 0.4), matsuoka=(0.02, 0.02)), th)["verdict"] == PARTLY


def test_c9_a_simplified_region_at_the_grid_top_is_a_bound_in_the_claims_favour(th):
    # the simplified regions at the top, the Matsuoka ones 0.5 m lower: at least 0.5
    row = verdict("C9", c9(censored=True), th)
    assert row["verdict"] == REPRODUCED and "at least 0.5" in row["reason"], row["reason"]
    # a bound below the threshold decides within the grid only: beyond it the difference may grow
    row = verdict("C9", c9(low=(-0.5, -0.5), high=(-0.5, -0.5), censored=True), th)
    assert row["verdict"] == NOT_REPRODUCED and "within the grid (beyond it the bound" in row["reason"]


def test_c9_a_pair_at_the_grid_top_in_both_models_is_a_tie(th):
    """Within the paper's range neither reaches lower there: the pair counts 0, and the
    simplified-alone pairs still make the mean a lower bound that decides."""
    tables = c9(low=(0.5, 0.5, 0.5), high=(0.5, 0.5, 0.5), censored=True)
    m = tables["matsuoka_highest"]
    tie = m.ball_mass == m.ball_mass.max()
    m.loc[tie, ["highest_in_grid", "censored_in_grid"]] = [2.0, True]
    row = verdict("C9", tables, th)
    assert row["verdict"] == REPRODUCED and "ties at 3" in row["reason"], row["reason"]
    assert "at least 0.4 " in row["reason"]  # (4 x 0.5 + 0) / 5 in every replicate


def test_c9_a_matsuoka_region_at_the_grid_top_is_a_bound_against_the_claim(th):
    tables = c9()
    assert verdict("C9", tables, th)["verdict"] == REPRODUCED
    m = tables["matsuoka_highest"]
    m.loc[(m.ball_mass == m.ball_mass.max()) & (m.replicate == 0), "censored_in_grid"] = True
    row = verdict("C9", tables, th)
    assert row["verdict"] == REPRODUCED and "at most" in row["reason"] and "within the grid (beyond" in row["reason"]
    # one-sided pairs of both kinds: no bound, the verdict within the grid
    s = tables["stability_highest"]
    s.loc[(s.ball_mass == s.ball_mass.min()) & (s.replicate == 1), "censored_in_grid"] = True
    row = verdict("C9", tables, th)
    assert row["verdict"] == REPRODUCED and "beyond the grid undetermined (both kinds)" in row["reason"]


def test_c9_a_matsuoka_region_that_succeeds_nowhere_reaches_lower(th):
    """No success in the grid: at most its lowest height, so the simplified model's lead
    there can only grow beyond the grid (in the claim's favour), never NaN."""
    tables = c9(low=(0.5, 0.5, 0.5), high=(0.5, 0.5, 0.5))
    m = tables["matsuoka_highest"]
    m.loc[m.ball_mass == m.ball_mass.max(), "highest_in_grid"] = np.nan
    row = verdict("C9", tables, th)
    assert row["verdict"] == REPRODUCED and "beyond the grid only growing at 3" in row["reason"], row["reason"]
    assert "at least 0.78 " in row["reason"]  # (4 x 0.5 + (2 - 0.1)) / 5
    # no height of either model anywhere: not a number
    for t in tables.values():
        t[["highest_in_grid", "lowest_in_grid"]] = np.nan
    assert verdict("C9", tables, th)["verdict"] == NOT_TESTABLE


@pytest.mark.parametrize("claim", ["C2", "C3", "C5", "C6", "C7", "C8", "C9"])
def test_a_sample_below_the_minimum_is_not_testable(claim, th):
    tight = {**th, "min_grid_points": 10**6}
    row = verdict(claim, PASSING[claim], tight)
    assert row["verdict"] == NOT_TESTABLE and "min_grid_points" in row["reason"]


#: grid claim -> tables of a sweep of which only ``converged`` converged
GRID = {
    "C2": lambda converged: {"phase_plane_fixed_points": fixed_points(), "eigen_sweep": sweep(converged=converged)},
    "C3": lambda converged: {"eigen_sweep": sweep(converged=converged)},
    "C5": lambda converged: {"eigen_sweep": sweep(converged=converged)},
    "C6": lambda converged: c6() | {"eigen_sweep": c6()["eigen_sweep"].assign(converged=_converged_share(converged))},
}


def _converged_share(share):
    """Every ``1 / (1 - share)``-th point failed (or only every ``1 / share``-th converged),
    spread over the light and heavy balls alike."""
    idx = np.arange(N)
    ok = idx % round(1 / (1 - share)) != 0 if share >= 0.5 else idx % round(1 / share) == 0
    return np.r_[ok, ok]


@pytest.mark.parametrize("claim", sorted(GRID))
def test_a_grid_that_did_not_converge_is_not_testable(claim, th):
    """Below min_converged_share of the declared grid a grid check decides nothing (the
    points that did not converge are counted, not dropped)."""
    assert verdict(claim, GRID[claim](0.9), th)["verdict"] == REPRODUCED
    row = verdict(claim, GRID[claim](0.05), th)
    assert row["verdict"] == NOT_TESTABLE and "min_converged_share" in row["reason"], row["reason"]


def test_c3_always_fails_on_any_converged_point_that_breaks_it(th):
    tables = c3()
    tables["eigen_sweep"].loc[0, "ev3_abs"] = 1e-6
    assert verdict("C3", tables, th)["verdict"] == NOT_REPRODUCED


def test_c7_is_decided_by_the_strict_cases_per_point(th):
    row = verdict("C7", limit_cases((1, 1, 0), settled=False, lenient=4), th)
    assert row["verdict"] == NOT_REPRODUCED and "lenient cases 12" in row["value"]
    # the rate of strict cases gets a Wilson interval
    row = verdict("C7", limit_cases((1, 1, 0)), th)
    assert "strict cases in 2 of 60" in row["value"] and "(Wilson)" in row["value"]
    # cases spread over different points: none in a majority of replicates at one point
    spread = limit_cases((1, 1, 0))
    lc = spread["limit_cases"]
    second = lc.replicate == 1
    for column in ("returned_high", "diverged_low"):
        lc.loc[second, column] = np.roll(lc.loc[second, column].to_numpy(), 1)
    assert verdict("C7", spread, th)["verdict"] == PARTLY
    assert verdict("C7", limit_cases((1, 1), points=3), th)["verdict"] == NOT_TESTABLE
    old = {"limit_cases": pd.DataFrame({"case": ["high_returns_low_diverges"]}), "boundary_curves": boundary_curves()}
    assert verdict("C7", old, th)["verdict"] == NOT_TESTABLE


def test_c7_the_boundary_band_is_a_diagnostic(th):
    """A NaN or negative band never vetoes the strict cases found by simulation."""
    for band in (-1.0, np.nan):
        tables = limit_cases((1, 1, 0), band=band)
        row = verdict("C7", tables, th)
        assert row["verdict"] == REPRODUCED, row["reason"]
        assert "band (diagnostic)" in row["reason"]


def test_c7_a_mass_never_stable_at_k_low_is_a_positive_band(th):
    from bbstudy.claims.specs import boundary_band

    curves = boundary_curves(band=-0.01, masses=4)
    low = curves.stiffness_level == "low"
    curves.loc[low & (curves.parameter_value == curves.parameter_value.max()), ["reason", "gain_critical"]] = [
        "never_stable",
        np.nan,
    ]
    band = boundary_band(curves).set_index("parameter_value").band
    top = curves.parameter_value.max()
    assert band[top] > 0 and (band.drop(top) < 0).all()


def test_diagnostic_checks_never_move_a_verdict(th):
    """Every diagnostic of every claim: the verdict of its passing tables stays when the
    diagnostic's rule would fail (its thresholds set out of reach)."""
    for spec in CLAIMS:
        diagnostics = [c for c in spec.checks if not c.decides]
        if not diagnostics:
            continue
        out_of_reach = dict(th)
        for c in diagnostics:
            for name in c.rule.thresholds():
                if not any(name in d.thresholds() for d in spec.deciding):
                    out_of_reach[name] = 1e300
        assert verdict(spec.id, PASSING[spec.id], out_of_reach)["verdict"] == REPRODUCED, spec.id


def test_one_replicate_says_it_has_no_interval(th):
    row = verdict("C8", c8(simplified=(0.4,), matsuoka=(0.1,)), th)
    assert "1 replicate: no interval" in row["value"]
    assert np.isnan(row["interval_low"])


# ------------------------------------------------------------------- intervals

#: Monte Carlo claim -> tables whose replicates straddle a threshold
STRADDLE = {
    "C4": importances((7.0, 9.0, 11.0, 13.0, 15.0)),  # mean 11 >= c4_min_ratio, interval across it
    "C8": c8(simplified=(0.2, 0.4)),
    "C9": c9(low=(-0.1, 0.3), high=(-0.1, 0.3)),
}


@pytest.mark.parametrize("claim", sorted(STRADDLE))
def test_an_interval_across_a_threshold_is_inconclusive(claim, th):
    row = verdict(claim, STRADDLE[claim], th)
    assert row["verdict"] == INCONCLUSIVE and "straddles" in row["reason"]
    assert row["interval_low"] < row["interval_high"]


@pytest.mark.parametrize("claim", sorted(STRADDLE))
def test_monte_carlo_claims_carry_an_interval(claim, th):
    row = verdict(claim, STRADDLE[claim], th)
    assert np.isfinite(row["interval_low"]) and np.isfinite(row["interval_high"])


def test_every_monte_carlo_claim_is_tested_for_its_interval():
    """C7 decides on a count over replicates per grid point (its Wilson interval is in its
    text, tested above); every other Monte Carlo claim has a straddle case."""
    monte_carlo = {s.id for s in CLAIMS if any(c.monte_carlo for c in s.deciding)}
    assert monte_carlo - {"C7"} == set(STRADDLE)


def test_non_monte_carlo_claims_have_nan_intervals(th):
    row = verdict("C5", PASSING["C5"], th)
    assert np.isnan(row["interval_low"]) and np.isnan(row["interval_high"])


# -------------------------------------------------------------------- the table


def test_the_claims_table_has_every_column_and_a_reason(cfg):
    tables = {k: v for t in PASSING.values() for k, v in t.items() if k not in ("stability_highest",)}
    table = evaluate_claims(tables, cfg, interval=interval)
    assert tuple(table.columns) == COLUMNS
    assert list(table.claim) == [s.id for s in CLAIMS]
    assert (table.reason.str.len() > 10).all() and (table.rule != "").all()
    assert set(table.verdict) <= set(VERDICTS)


def test_the_config_thresholds_are_all_declared(cfg):
    """Every threshold a spec names is in the config's claims section, and none is unused."""
    named = {t for s in CLAIMS for t in s.thresholds}
    metric_parameters = {"c5_band", "c6_mass_limit", "c4_evaluator", "region_definition", "what_if"}
    assert named <= set(cfg["claims"])
    assert set(cfg["claims"]) - named <= metric_parameters


def test_a_threshold_change_moves_the_table(cfg):
    strict = merge_config(cfg, {"claims": {"c1_fixed_tolerance": 1e-8}})
    table = evaluate_claims(differences(fixed=5e-8), strict, interval=interval)
    assert table.set_index("claim").loc["C1", "verdict"] == NOT_REPRODUCED


# ------------------------------------------------ C4: decided over independent studies


def test_c4_ratios_of_the_studies_straddling_the_threshold_are_inconclusive(th):
    row = verdict("C4", STRADDLE["C4"], th)
    assert row["verdict"] == INCONCLUSIVE and "straddles" in row["reason"] and "c4_min_ratio" in row["reason"]
    mean, low, high = replicate_interval([7.0, 9.0, 11.0, 13.0, 15.0], 0.95)
    assert row["value"].startswith("importance_ratio: 11 [") and (row["interval_low"], row["interval_high"]) == (
        low,
        high,
    )
    assert low < th["c4_min_ratio"] < high and mean == pytest.approx(11.0)


def test_c4_ratios_all_well_above_the_threshold_reproduce(th):
    row = verdict("C4", importances((20.0, 22.0, 25.0, 30.0, 21.0)), th)
    assert row["verdict"] == REPRODUCED, row["reason"]
    assert th["c4_min_ratio"] < row["interval_low"] < row["interval_high"]
    assert "mean of 5 studies (20, 22, 25, 30, 21)" in row["value"] and "(n = 5)" in row["value"]


def test_c4_all_below_the_partial_ratio_is_not_reproduced(th):
    row = verdict("C4", importances((1.0, 1.2, 1.1, 0.9, 1.3)), th)
    assert row["verdict"] == NOT_REPRODUCED, row["reason"]


def test_c4_with_fewer_studies_than_c4_min_studies_is_not_testable(th):
    row = verdict("C4", importances((20.0, 22.0, 25.0, 30.0)), th)
    assert row["verdict"] == NOT_TESTABLE
    assert "n below c4_min_studies = 5" in row["reason"] and "c4_min_studies" in row["thresholds"]
    assert verdict("C4", importances(20.0, studies=1), th)["verdict"] == NOT_TESTABLE
    assert verdict("C4", importances(20.0, studies=5), {**th, "c4_min_studies": 6})["verdict"] == NOT_TESTABLE


def test_c4_a_nan_ratio_in_one_study_is_not_a_number_never_skipped(th):
    tables = importances((20.0, 22.0, 25.0, 30.0, 21.0, 24.0))  # six studies: five would still decide
    imp = tables["sensitivity_importances"]
    imp.loc[(imp.study == 3) & (imp.evaluator == "fanova") & (imp.parameter == "gain"), "importance"] = np.nan
    row = verdict("C4", tables, th)
    assert row["verdict"] == NOT_TESTABLE and "not a number" in row["reason"], row["reason"]
    # a study whose primary evaluator is missing is a NaN too, not a smaller sample
    gone = imp[~((imp.study == 3) & (imp.evaluator == "fanova"))]
    row = verdict("C4", {"sensitivity_importances": gone}, th)
    assert row["verdict"] == NOT_TESTABLE and "not a number" in row["reason"], row["reason"]


def test_c4_without_the_study_column_is_not_testable(th):
    old = importances(20.0, studies=1)["sensitivity_importances"].drop(columns="study")
    row = verdict("C4", {"sensitivity_importances": old}, th)
    assert row["verdict"] == NOT_TESTABLE and "lacks column(s) study" in row["reason"]


def _c4_mutated(metric):
    """C4 with its one check's metric replaced by ``metric(original, tables, th, interval)``."""
    spec = BY_ID["C4"]
    (check,) = spec.checks
    mutated = replace(check, metric=lambda t, th, interval: metric(check.metric, t, th, interval))
    return replace(spec, checks=(mutated,))


def _without_interval(original, t, th, interval):
    m = original(t, th, interval)
    return replace(m, interval_low=np.nan, interval_high=np.nan)


def _study_0_five_times(original, t, th, interval):
    """One study's importances relabelled as five studies: no independent spread."""
    imp = t["sensitivity_importances"]
    first = imp[imp.study == 0]
    copies = pd.concat([first.assign(study=s) for s in range(5)], ignore_index=True)
    return original({**t, "sensitivity_importances": copies}, th, interval)


@pytest.mark.parametrize(
    ("mutation", "decided"),
    [(_without_interval, REPRODUCED), (_study_0_five_times, PARTLY)],
    ids=["without the interval", "one study"],
)
def test_c4_mutation_the_interval_over_the_studies_decides(monkeypatch, th, mutation, decided):
    """The straddling studies are inconclusive; the same metric without the interval, or
    on one study alone, decides them: the interval over independent studies is what
    keeps the verdict open."""
    assert verdict("C4", STRADDLE["C4"], th)["verdict"] == INCONCLUSIVE
    monkeypatch.setitem(BY_ID, "C4", _c4_mutated(mutation))
    row = verdict("C4", STRADDLE["C4"], th)
    assert row["verdict"] == decided, row["reason"]
    assert row["verdict"] != INCONCLUSIVE
