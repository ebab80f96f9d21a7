"""The claims report: every quantitative claim of the paper checked with numbers (issue 8).

Design notes: ``docs/design.md``, section ``bbstudy.claims.verdicts``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bbstudy.claims.findings import replace_block
from bbstudy.io.paths import OUTPUTS

REPRODUCED, PARTLY, NOT_REPRODUCED, NOT_TESTABLE = "reproduced", "partly", "not_reproduced", "not_testable"


@dataclass
class Claim:
    """One row of the claims table."""

    claim: str
    section: str
    statement: str
    metric: str
    value: str
    verdict: str
    source: str
    reason: str = ""
    what_if: str = ""


def _fmt(x, digits=3):
    if x is None or (isinstance(x, float) and not np.isfinite(x)):
        return "nan"
    if isinstance(x, (float, np.floating)):
        return f"{x:.{digits}g}"
    return str(x)


def stiffness_ratio(sweep):
    """``(rho_high - rho_low) / rho_low`` per (ball mass, gain, height) of an eigen sweep."""
    keys = ["ball_mass", "gain", "target_height"]
    ok = sweep[sweep.converged]
    lo = ok[ok.stiffness_level == "low"].set_index(keys).spectral_radius
    hi = ok[ok.stiffness_level == "high"].set_index(keys).spectral_radius
    r = ((hi - lo) / lo).dropna()
    return r.reset_index(name="ratio")


# ------------------------------------------------------------------------ claims


def claim_c1(t, th):
    d = t.get("fig3_differences")
    if d is None:
        return Claim(
            "C1",
            "III.A.2, Fig. 3",
            "the discretized map and the continuous system agree",
            "",
            "",
            NOT_TESTABLE,
            OUTPUTS["fig3_differences"],
            "the Fig. 3 stage is not in this run",
        )
    fixed = d[d.contact_end == "fixed"]
    sep = d[d.contact_end != "fixed"]
    f_amp = float(fixed.max_amplitude_difference.max())
    s_apex = float(sep.max_apex_difference.max()) if len(sep) else np.nan
    ok_fixed = f_amp <= th["c1_fixed_tolerance"]
    ok_sep = bool(len(sep)) and s_apex <= th["c1_separation_apex_tolerance"]
    verdict = REPRODUCED if ok_fixed and ok_sep else (PARTLY if ok_fixed else NOT_REPRODUCED)
    c = Claim(
        "C1",
        "III.A.2, Fig. 3",
        "the discretized map and the continuous system agree (minor differences)",
        "max |A_cont - A_map| with fixed contact [m]; max |apex_cont - apex_map| with separation [m]",
        f"{_fmt(f_amp)}; {_fmt(s_apex)}",
        verdict,
        f"{OUTPUTS['fig3_differences']}, Fig. 3",
    )
    if verdict != REPRODUCED:
        c.reason = (
            "the map ends every contact after exactly T_c while the continuous system ends it at separation "
            "(MODEL 4); the difference is that of the contact-end rule"
        )
    return c


def claim_c2(t, th):
    fp, sw = t.get("phase_plane_fixed_points"), t.get("eigen_sweep")
    if fp is None:
        return Claim(
            "C2",
            "III.A.3, Fig. 4",
            "the equilibrium amplitude is smaller with higher stiffness",
            "",
            "",
            NOT_TESTABLE,
            OUTPUTS["phase_plane_fixed_points"],
            "the phase-plane stage is not in this run",
        )
    a = fp.set_index("stiffness_level").A
    share = np.nan
    if sw is not None:
        keys = ["ball_mass", "gain", "target_height"]
        ok = sw[sw.converged]
        lo = ok[ok.stiffness_level == "low"].set_index(keys).A
        hi = ok[ok.stiffness_level == "high"].set_index(keys).A
        share = float(((hi - lo) < 0).mean())
    default_ok = bool(a["high"] < a["low"])
    grid_ok = np.isnan(share) or share >= th["c2_min_share"]
    verdict = REPRODUCED if default_ok and grid_ok else (PARTLY if default_ok or share > 0.5 else NOT_REPRODUCED)
    c = Claim(
        "C2",
        "III.A.3, Fig. 4",
        "the equilibrium amplitude is smaller with higher stiffness",
        "A* at K_high and K_low (default) [mm]; share of the eigen grid with A*(K_high) < A*(K_low)",
        f"{a['high'] * 1e3:.3f} vs {a['low'] * 1e3:.3f}; {_fmt(share)}",
        verdict,
        f"{OUTPUTS['phase_plane_fixed_points']}, {OUTPUTS['eigen_sweep']}, Fig. 4",
    )
    if verdict != REPRODUCED:
        c.reason = "the amplitude needed depends on the ball stiffness rule (MODEL 2), which couples k_b to k_r"
    return c


def claim_c3(t, th):
    sw = t.get("eigen_sweep")
    if sw is None:
        return Claim(
            "C3",
            "IV.A.1",
            "one eigenvalue below 1e-15, a complex-conjugate pair, one real",
            "",
            "",
            NOT_TESTABLE,
            OUTPUTS["eigen_sweep"],
            "the eigen sweep is not in this run",
        )
    ok = sw[sw.converged]
    zero = float(ok.ev3_abs.max())
    labels = ok[["ev0_label", "ev1_label", "ev2_label"]]
    pair = (labels == "complex").sum(axis=1) == 2
    share = float(pair.mean())
    zero_ok = zero <= th["c3_zero_tolerance"]
    verdict = REPRODUCED if zero_ok and share >= th["c3_min_complex_share"] else (PARTLY if zero_ok else NOT_REPRODUCED)
    c = Claim(
        "C3",
        "IV.A.1",
        "one eigenvalue below 1e-15, a complex-conjugate pair, one real",
        "max |zero eigenvalue| over the grid; share of fixed points with a complex pair (else three reals)",
        f"{_fmt(zero)}; {_fmt(share)}",
        verdict,
        ", ".join((OUTPUTS["eigen_sweep"], OUTPUTS["eigen_attribution"])),
    )
    if verdict != REPRODUCED:
        c.reason = (
            "for heavy balls or small gains the complex pair splits into two reals: the pair is a property of "
            "the grid's region, not of the model"
        )
    return c


def claim_c4(t, th, what_if=None):
    imp = t.get("sensitivity_importances")
    if imp is None:
        return Claim(
            "C4",
            "IV.A.2 (Optuna)",
            "lambda matters far more than stiffness for the largest eigenvalue",
            "",
            "",
            NOT_TESTABLE,
            OUTPUTS["sensitivity_importances"],
            "the Optuna stage is not in this run",
        )
    ratios = {}
    for ev, grp in imp.groupby("evaluator"):
        g = grp.set_index("parameter").importance
        stiff = g.get("arm_stiffness", np.nan)
        ratios[ev] = float(g.get("gain", np.nan) / stiff) if stiff and np.isfinite(stiff) and stiff > 0 else np.inf
    low = min(ratios.values())
    verdict = REPRODUCED if low >= th["c4_min_ratio"] else (PARTLY if low >= th["c4_partial_ratio"] else NOT_REPRODUCED)
    c = Claim(
        "C4",
        "IV.A.2 (Optuna)",
        "lambda matters far more than stiffness for the largest eigenvalue",
        "importance(lambda) / importance(arm stiffness), per evaluator",
        "; ".join(f"{k}: {_fmt(v)}" for k, v in sorted(ratios.items())),
        verdict,
        f"{OUTPUTS['sensitivity_importances']}, sensitivity figures",
    )
    if verdict != REPRODUCED:
        top = imp.sort_values("importance", ascending=False).groupby("evaluator").parameter.first()
        c.reason = (
            "the evaluators disagree on what matters: PED-ANOVA asks what sets the best trials apart, fANOVA "
            "what explains the variance; the most important parameter is "
            + ", ".join(f"{p} ({ev})" for ev, p in sorted(top.items()))
            + ", and importances depend on the search ranges (config sensitivity.search_space; Q is assumed, "
            "MODEL 1)"
        )
        parts = []
        pd_table = t.get("sensitivity_partial_dependence")
        if pd_table is not None:
            sw = pd_table[pd_table.method == "sweep_at_defaults"]
            rng = sw.groupby("parameter").spectral_radius.agg(lambda x: float(x.max() - x.min()))
            parts.append(
                "sweeps at the defaults (sensitivity/partial_dependence.parquet): the spectral radius "
                "spans " + ", ".join(f"{_fmt(v)} along {k}" for k, v in sorted(rng.items()))
            )
        if what_if is not None:
            parts.append(what_if("c4"))
        if parts:
            c.what_if = "what-if: " + "; ".join(parts)
    return c


def claim_c5(t, th, what_if=None):
    sw = t.get("eigen_sweep")
    if sw is None:
        return Claim(
            "C5",
            "IV.A.2",
            "high stiffness makes the largest eigenvalue 5 to 15 % smaller",
            "",
            "",
            NOT_TESTABLE,
            OUTPUTS["eigen_sweep"],
            "the eigen sweep is not in this run",
        )
    r = stiffness_ratio(sw).ratio
    lo_b, hi_b = th["c5_band"]
    med, share = float(r.median()), float(((r >= lo_b) & (r <= hi_b)).mean())
    smaller = float((r < 0).mean())
    if lo_b <= med <= hi_b and share >= th["c5_min_share"]:
        verdict = REPRODUCED
    elif med < 0:
        verdict = PARTLY
    else:
        verdict = NOT_REPRODUCED
    c = Claim(
        "C5",
        "IV.A.2",
        "high stiffness makes the largest eigenvalue 5 to 15 % smaller than low stiffness",
        "(rho_high - rho_low)/rho_low over the eigen grid: median; share in the 5-15 % band; share smaller",
        f"{_fmt(med)}; {_fmt(share)}; {_fmt(smaller)}",
        verdict,
        f"{OUTPUTS['eigen_sweep']}, Fig. 5",
    )
    if verdict != REPRODUCED:
        c.reason = (
            "with the paper's eq. (3) the ball stiffness barely depends on k_r (MODEL 2) and the arm damping "
            "c_r = 5 N s/m is assumed (MODEL 1), so the arm's stiffness hardly enters the 25 ms contact"
        )
        if what_if is not None:
            c.what_if = what_if("c5")
    return c


def claim_c6(t, th, what_if=None):
    sw = t.get("eigen_sweep")
    if sw is None:
        return Claim(
            "C6",
            "IV.A.2",
            "below about 20 g, high stiffness is counterproductive (destabilises)",
            "",
            "",
            NOT_TESTABLE,
            OUTPUTS["eigen_sweep"],
            "the eigen sweep is not in this run",
        )
    r = stiffness_ratio(sw)
    light, heavy = r[r.ball_mass < th["c6_mass_limit"]], r[r.ball_mass >= th["c6_mass_limit"]]
    if not len(light):
        return Claim(
            "C6",
            "IV.A.2",
            "below about 20 g, high stiffness is counterproductive (destabilises)",
            "share of light-ball points with rho_high > rho_low",
            "no grid point below the limit",
            NOT_TESTABLE,
            OUTPUTS["eigen_sweep"],
            "the eigen grid has no ball mass below c6_mass_limit",
        )
    s_light, s_heavy = float((light.ratio > 0).mean()), float((heavy.ratio > 0).mean()) if len(heavy) else np.nan
    if s_light >= th["c6_min_share"] and (np.isnan(s_heavy) or s_heavy < th["c6_min_share"]):
        verdict = REPRODUCED
    elif s_light >= th["c6_min_share"]:
        verdict = PARTLY  # high stiffness destabilises light balls, but not only light ones
    else:
        verdict = NOT_REPRODUCED
    c = Claim(
        "C6",
        "IV.A.2",
        "for ball masses below about 20 g, high stiffness is counterproductive: it destabilises",
        "share of points with rho_high > rho_low: light balls; heavier balls",
        f"{_fmt(s_light)}; {_fmt(s_heavy)}",
        verdict,
        f"{OUTPUTS['eigen_sweep']}, Fig. 5",
    )
    if verdict != REPRODUCED:
        c.reason = (
            "the sign of the stiffness effect follows the gain more than the ball mass (Fig. 5), which points "
            "at the ball stiffness rule and the assumed arm damping (MODEL 1-2)"
        )
        if what_if is not None:
            c.what_if = what_if("c6")
    return c


def claim_c7(t, th, what_if=None):
    lc = t.get("limit_cases")
    if lc is None:
        return Claim(
            "C7",
            "IV.A.2, Fig. 6",
            "limit cases exist: after the perturbation K_high returns, K_low diverges",
            "",
            "",
            NOT_TESTABLE,
            OUTPUTS["limit_cases"],
            "the perturbation stage is not in this run",
        )
    n = int((lc.case == "high_returns_low_diverges").sum())
    rev = int((lc.case == "low_returns_high_diverges").sum())
    verdict = REPRODUCED if n > 0 else NOT_REPRODUCED
    c = Claim(
        "C7",
        "IV.A.2, Fig. 6",
        (
            "limit cases exist where, after a mass perturbation at the 25th impact, "
            "K_high converges back and K_low diverges"
        ),
        "grid points where K_high returns and K_low diverges; the opposite; grid size",
        f"{n}; {rev}; {len(lc)}",
        verdict,
        f"{OUTPUTS['limit_cases']}, Fig. 6",
    )
    if verdict != REPRODUCED:
        c.reason = (
            "the stiffness hardly moves the perturbed system's stability boundary in lambda (C5), so limit "
            "cases can only exist in the narrow band of gains between the two boundaries, and only if K_high's "
            "boundary is the higher one"
        )
        if what_if is not None:
            c.what_if = what_if("c7")
    return c


def claim_c8(t, th, what_if=None):
    hi = t.get("stability_highest")
    if hi is None:
        return Claim(
            "C8",
            "IV.B, Fig. 7-8",
            "high stiffness enlarges the stability region (~10 cm Matsuoka, >30 cm simplified)",
            "",
            "",
            NOT_TESTABLE,
            OUTPUTS["stability_highest"],
            "the stability-region stage is not in this run",
        )
    piv = hi.pivot(index="ball_mass", columns="stiffness_level", values="highest_height")
    gain_s = float((piv["high"] - piv["low"]).mean())
    censored = bool(hi[hi.stiffness_level.isin(["low", "high"])].reached_grid_top.all())
    mh = t.get("matsuoka_highest")
    if mh is not None:
        pm = mh.pivot(index="ball_mass", columns="stiffness_level", values="highest_height")
        gain_m = float((pm["high"] - pm["low"]).mean())
    else:
        gain_m = np.nan
    ok_s = gain_s >= th["c8_simplified_gain"]
    ok_m = np.isfinite(gain_m) and gain_m >= th["c8_matsuoka_gain"]
    if ok_s and ok_m:
        verdict = REPRODUCED
    elif ok_s or ok_m or gain_s > 0 or (np.isfinite(gain_m) and gain_m > 0):
        verdict = PARTLY
    else:
        verdict = NOT_REPRODUCED
    value = (
        f"simplified: {_fmt(gain_s)} m{' (both regions reach the top of the height grid)' if censored else ''}; "
        f"Matsuoka: {_fmt(gain_m)} m" + ("" if mh is not None else " (Matsuoka stage not in this run)")
    )
    c = Claim(
        "C8",
        "IV.B, Fig. 7-8",
        "high stiffness enlarges the stability region, by about 10 cm (Matsuoka) and over 30 cm (simplified)",
        "mean over ball masses of highest height(K_high) - highest height(K_low)",
        value,
        verdict,
        f"{OUTPUTS['stability_highest']}, Fig. 8" + (", Fig. 7" if mh is not None else ""),
    )
    if verdict != REPRODUCED:
        c.reason = (
            "the simplified model has no actuator or energy limit (MODEL 5): its amplitude grows with the "
            "target and its stability does not depend on the height, so stiffness cannot move a limit it "
            "does not have"
        )
        if np.isfinite(gain_m) and not ok_m:
            c.reason += (
                "; the Matsuoka loop was calibrated at K_low only (MODEL 8), so at K_high it runs on "
                "parameters tuned for the other arm" + _floquet_evidence(t.get("matsuoka_floquet"))
            )
        if what_if is not None:
            c.what_if = what_if("c8")
    return c


def _floquet_evidence(floquet):
    """Where the Floquet analysis finds each stiffness's orbit unstable (or none)."""
    if floquet is None or not len(floquet):
        return ""
    parts = []
    for level in ("low", "high"):
        g = floquet[(floquet.stiffness_level == level) & floquet.found]
        bad = g[~g.stable].target_height
        parts.append(
            f"{level}: orbit unstable at h_p = {', '.join(_fmt(h) for h in bad)} m"
            if len(bad)
            else f"{level}: every orbit found ({len(g)}) stable"
        )
    return " (Floquet multipliers at the default ball, matsuoka/floquet.parquet: " + "; ".join(parts) + ")"


def claim_c9(t, th):
    hi, mh = t.get("stability_highest"), t.get("matsuoka_highest")
    if hi is None or mh is None:
        return Claim(
            "C9",
            "IV.B",
            "the Matsuoka loop reaches lower target heights than the simplified model",
            "",
            "",
            NOT_TESTABLE,
            ", ".join((OUTPUTS["stability_highest"], OUTPUTS["matsuoka_highest"])),
            "the Matsuoka stability-region stage is not in this run",
        )
    s = hi[hi.stiffness_level.isin(["low", "high"])].groupby("stiffness_level").highest_height.mean()
    m = mh[mh.stiffness_level.isin(["low", "high"])].groupby("stiffness_level").highest_height.mean()
    lower = [(s[k] - m[k] > th["c9_min_difference"]) for k in ("low", "high") if k in m and k in s]
    verdict = REPRODUCED if lower and all(lower) else (PARTLY if any(lower) else NOT_REPRODUCED)
    c = Claim(
        "C9",
        "IV.B",
        "the Matsuoka loop reaches lower target heights than the simplified model",
        "mean highest height over ball masses, Matsuoka vs simplified, per stiffness [m]",
        "; ".join(f"{k}: {_fmt(m.get(k, np.nan))} vs {_fmt(s.get(k, np.nan))}" for k in ("low", "high")),
        verdict,
        "matsuoka/highest.parquet, stability/highest.parquet, Fig. 7-8",
    )
    if verdict != REPRODUCED:
        c.reason = "the Matsuoka loop's calibration (MODEL 8) sets its usable height range"
    return c


# ---------------------------------------------------------------------- what-ifs


# ------------------------------------------------------------------------- table


def claims_markdown(table, run, config_hash, commit):
    """The claims table as a Markdown section (report and README)."""
    lines = [
        f"Claims of the paper checked on run `{run}` (config hash `{config_hash[:12]}`, commit `{commit[:12]}`).",
        "Verdicts are computed from the thresholds in `config.yaml` (`claims`), fixed before the numbers.",
        "",
        "| claim | paper | metric | value | verdict | from |",
        "|---|---|---|---|---|---|",
    ]

    def cell(text):
        return str(text).replace("|", "\\|")  # a literal | would split the Markdown cell

    for r in table.itertuples():
        lines.append(
            f"| {r.claim} ({cell(r.section)}) | {cell(r.statement)} | {cell(r.metric)} | {cell(r.value)} | "
            f"**{r.verdict}** | {cell(r.source)} |"
        )
    notes = [r for r in table.itertuples() if r.verdict != REPRODUCED]
    if notes:
        lines += ["", "Where the verdict is not `reproduced`:", ""]
        for r in notes:
            text = f"- **{r.claim}** ({r.verdict}): " + (r.reason or "see the metric")
            if r.what_if:
                text += f". {r.what_if}"
            lines.append(text + ".")
    return "\n".join(lines) + "\n"


#: the tables each claim reads, relative to results/<run>/
TABLE_PATHS = {
    "fig3_differences": OUTPUTS["fig3_differences"],
    "phase_plane_fixed_points": OUTPUTS["phase_plane_fixed_points"],
    "eigen_sweep": OUTPUTS["eigen_sweep"],
    "limit_cases": OUTPUTS["limit_cases"],
    "stability_highest": OUTPUTS["stability_highest"],
    "sensitivity_importances": OUTPUTS["sensitivity_importances"],
    "sensitivity_partial_dependence": OUTPUTS["sensitivity_partial_dependence"],
    "matsuoka_highest": OUTPUTS["matsuoka_highest"],
    "matsuoka_floquet": OUTPUTS["matsuoka_floquet"],
}

README_START = "<!-- claims:start (generated by `bbstudy claims --run default --readme README.md`) -->"
README_END = "<!-- claims:end -->"


def update_readme(readme_text, section):
    """Replace the generated claims section of the README (between the markers)."""

    return replace_block(readme_text, README_START, README_END, section)
