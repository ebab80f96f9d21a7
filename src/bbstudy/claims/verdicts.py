"""The claims report: every quantitative claim of the paper checked with numbers (issue 8).

Each claim has a metric computed from a run's cached tables, the paper's statement, a
verdict computed from thresholds fixed in ``config.yaml`` (section ``claims``) before the
numbers were seen, and the table or figure it comes from. A claim the run cannot test
(its stage is not in the DAG, or the grid is too small) says why.

Verdicts: ``reproduced``, ``partly``, ``not_reproduced``, ``not_testable``.

Where the verdict disagrees with the paper, the row names the most likely reason (a
model choice of MODEL.md or an assumed parameter) and the result of a small what-if
computation that tests it, run here (cheap: fixed points and Jacobians, or a few map
runs; nothing heavy is recomputed).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import pandas as pd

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
        return Claim("C1", "III.A.2, Fig. 3", "the discretized map and the continuous system agree", "", "", NOT_TESTABLE,
                     "fig3/differences.parquet", "the Fig. 3 stage is not in this run")
    fixed = d[d.contact_end == "fixed"]
    sep = d[d.contact_end != "fixed"]
    f_amp = float(fixed.max_amplitude_difference.max())
    s_apex = float(sep.max_apex_difference.max()) if len(sep) else np.nan
    ok_fixed = f_amp <= th["c1_fixed_tolerance"]
    ok_sep = bool(len(sep)) and s_apex <= th["c1_separation_apex_tolerance"]
    verdict = REPRODUCED if ok_fixed and ok_sep else (PARTLY if ok_fixed else NOT_REPRODUCED)
    c = Claim("C1", "III.A.2, Fig. 3", "the discretized map and the continuous system agree (minor differences)",
              "max |A_cont - A_map| with fixed contact [m]; max |apex_cont - apex_map| with separation [m]",
              f"{_fmt(f_amp)}; {_fmt(s_apex)}", verdict, "fig3/differences.parquet, Fig. 3")
    if verdict != REPRODUCED:
        c.reason = ("the map ends every contact after exactly T_c while the continuous system ends it at separation "
                    "(MODEL 4); the difference is that of the contact-end rule")
    return c


def claim_c2(t, th):
    fp, sw = t.get("phase_plane_fixed_points"), t.get("eigen_sweep")
    if fp is None:
        return Claim("C2", "III.A.3, Fig. 4", "the equilibrium amplitude is smaller with higher stiffness", "", "",
                     NOT_TESTABLE, "phase_plane/fixed_points.parquet", "the phase-plane stage is not in this run")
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
    c = Claim("C2", "III.A.3, Fig. 4", "the equilibrium amplitude is smaller with higher stiffness",
              "A* at K_high and K_low (default) [mm]; share of the eigen grid with A*(K_high) < A*(K_low)",
              f"{a['high'] * 1e3:.3f} vs {a['low'] * 1e3:.3f}; {_fmt(share)}", verdict,
              "phase_plane/fixed_points.parquet, eigen/sweep.parquet, Fig. 4")
    if verdict != REPRODUCED:
        c.reason = "the amplitude needed depends on the ball stiffness rule (MODEL 2), which couples k_b to k_r"
    return c


def claim_c3(t, th):
    sw = t.get("eigen_sweep")
    if sw is None:
        return Claim("C3", "IV.A.1", "one eigenvalue below 1e-15, a complex-conjugate pair, one real", "", "",
                     NOT_TESTABLE, "eigen/sweep.parquet", "the eigen sweep is not in this run")
    ok = sw[sw.converged]
    zero = float(ok.ev3_abs.max())
    labels = ok[["ev0_label", "ev1_label", "ev2_label"]]
    pair = (labels == "complex").sum(axis=1) == 2
    share = float(pair.mean())
    zero_ok = zero <= th["c3_zero_tolerance"]
    verdict = REPRODUCED if zero_ok and share >= th["c3_min_complex_share"] else (PARTLY if zero_ok else NOT_REPRODUCED)
    c = Claim("C3", "IV.A.1", "one eigenvalue below 1e-15, a complex-conjugate pair, one real",
              "max |zero eigenvalue| over the grid; share of fixed points with a complex pair (else three reals)",
              f"{_fmt(zero)}; {_fmt(share)}", verdict, "eigen/sweep.parquet, eigen/attribution.parquet")
    if verdict != REPRODUCED:
        c.reason = ("for heavy balls or small gains the complex pair splits into two reals: the pair is a property of "
                    "the grid's region, not of the model")
    return c


def claim_c4(t, th, what_if=None):
    imp = t.get("sensitivity_importances")
    if imp is None:
        return Claim("C4", "IV.A.2 (Optuna)", "lambda matters far more than stiffness for the largest eigenvalue", "",
                     "", NOT_TESTABLE, "sensitivity/importances.parquet", "the Optuna stage is not in this run")
    ratios = {}
    for ev, grp in imp.groupby("evaluator"):
        g = grp.set_index("parameter").importance
        stiff = g.get("arm_stiffness", np.nan)
        ratios[ev] = float(g.get("gain", np.nan) / stiff) if stiff and np.isfinite(stiff) and stiff > 0 else np.inf
    low = min(ratios.values())
    verdict = REPRODUCED if low >= th["c4_min_ratio"] else (PARTLY if low >= th["c4_partial_ratio"] else NOT_REPRODUCED)
    c = Claim("C4", "IV.A.2 (Optuna)", "lambda matters far more than stiffness for the largest eigenvalue",
              "importance(lambda) / importance(arm stiffness), per evaluator",
              "; ".join(f"{k}: {_fmt(v)}" for k, v in sorted(ratios.items())), verdict,
              "sensitivity/importances.parquet, sensitivity figures")
    if verdict != REPRODUCED:
        top = imp.sort_values("importance", ascending=False).groupby("evaluator").parameter.first()
        c.reason = ("the evaluators disagree on what matters: PED-ANOVA asks what sets the best trials apart, fANOVA "
                    "what explains the variance; the most important parameter is "
                    + ", ".join(f"{p} ({ev})" for ev, p in sorted(top.items()))
                    + ", and importances depend on the search ranges (config sensitivity.search_space; Q is assumed, "
                    "MODEL 1)")
        parts = []
        pd_table = t.get("sensitivity_partial_dependence")
        if pd_table is not None:
            sw = pd_table[pd_table.method == "sweep_at_defaults"]
            rng = sw.groupby("parameter").spectral_radius.agg(lambda x: float(x.max() - x.min()))
            parts.append("sweeps at the defaults (sensitivity/partial_dependence.parquet): the spectral radius "
                         "spans " + ", ".join(f"{_fmt(v)} along {k}" for k, v in sorted(rng.items())))
        if what_if is not None:
            parts.append(what_if("c4"))
        if parts:
            c.what_if = "what-if: " + "; ".join(parts)
    return c


def claim_c5(t, th, what_if=None):
    sw = t.get("eigen_sweep")
    if sw is None:
        return Claim("C5", "IV.A.2", "high stiffness makes the largest eigenvalue 5 to 15 % smaller", "", "",
                     NOT_TESTABLE, "eigen/sweep.parquet", "the eigen sweep is not in this run")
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
    c = Claim("C5", "IV.A.2", "high stiffness makes the largest eigenvalue 5 to 15 % smaller than low stiffness",
              "(rho_high - rho_low)/rho_low over the eigen grid: median; share in the 5-15 % band; share smaller",
              f"{_fmt(med)}; {_fmt(share)}; {_fmt(smaller)}", verdict, "eigen/sweep.parquet, Fig. 5")
    if verdict != REPRODUCED:
        c.reason = ("with the paper's eq. (3) the ball stiffness barely depends on k_r (MODEL 2) and the arm damping "
                    "c_r = 5 N s/m is assumed (MODEL 1), so the arm's stiffness hardly enters the 25 ms contact")
        if what_if is not None:
            c.what_if = what_if("c5")
    return c


def claim_c6(t, th, what_if=None):
    sw = t.get("eigen_sweep")
    if sw is None:
        return Claim("C6", "IV.A.2", "below about 20 g, high stiffness is counterproductive (destabilises)", "", "",
                     NOT_TESTABLE, "eigen/sweep.parquet", "the eigen sweep is not in this run")
    r = stiffness_ratio(sw)
    light, heavy = r[r.ball_mass < th["c6_mass_limit"]], r[r.ball_mass >= th["c6_mass_limit"]]
    if not len(light):
        return Claim("C6", "IV.A.2", "below about 20 g, high stiffness is counterproductive (destabilises)",
                     "share of light-ball points with rho_high > rho_low", "no grid point below the limit",
                     NOT_TESTABLE, "eigen/sweep.parquet", "the eigen grid has no ball mass below c6_mass_limit")
    s_light, s_heavy = float((light.ratio > 0).mean()), float((heavy.ratio > 0).mean()) if len(heavy) else np.nan
    if s_light >= th["c6_min_share"] and (np.isnan(s_heavy) or s_heavy < th["c6_min_share"]):
        verdict = REPRODUCED
    elif s_light >= th["c6_min_share"]:
        verdict = PARTLY  # high stiffness destabilises light balls, but not only light ones
    else:
        verdict = NOT_REPRODUCED
    c = Claim("C6", "IV.A.2", "for ball masses below about 20 g, high stiffness is counterproductive: it destabilises",
              "share of points with rho_high > rho_low: light balls; heavier balls",
              f"{_fmt(s_light)}; {_fmt(s_heavy)}", verdict, "eigen/sweep.parquet, Fig. 5")
    if verdict != REPRODUCED:
        c.reason = ("the sign of the stiffness effect follows the gain more than the ball mass (Fig. 5), which points "
                    "at the ball stiffness rule and the assumed arm damping (MODEL 1-2)")
        if what_if is not None:
            c.what_if = what_if("c6")
    return c


def claim_c7(t, th, what_if=None):
    lc = t.get("limit_cases")
    if lc is None:
        return Claim("C7", "IV.A.2, Fig. 6", "limit cases exist: after the perturbation K_high returns, K_low diverges",
                     "", "", NOT_TESTABLE, "perturbation/limit_cases.parquet", "the perturbation stage is not in this run")
    n = int((lc.case == "high_returns_low_diverges").sum())
    rev = int((lc.case == "low_returns_high_diverges").sum())
    verdict = REPRODUCED if n > 0 else NOT_REPRODUCED
    c = Claim("C7", "IV.A.2, Fig. 6",
              "limit cases exist where, after a mass perturbation at the 25th impact, K_high converges back and K_low diverges",
              "grid points where K_high returns and K_low diverges; the opposite; grid size",
              f"{n}; {rev}; {len(lc)}", verdict, "perturbation/limit_cases.parquet, Fig. 6")
    if verdict != REPRODUCED:
        c.reason = ("the stiffness hardly moves the perturbed system's stability boundary in lambda (C5), so limit "
                    "cases can only exist in the narrow band of gains between the two boundaries, and only if K_high's "
                    "boundary is the higher one")
        if what_if is not None:
            c.what_if = what_if("c7")
    return c


def claim_c8(t, th, what_if=None):
    hi = t.get("stability_highest")
    if hi is None:
        return Claim("C8", "IV.B, Fig. 7-8", "high stiffness enlarges the stability region (~10 cm Matsuoka, >30 cm simplified)",
                     "", "", NOT_TESTABLE, "stability/highest.parquet", "the stability-region stage is not in this run")
    piv = hi.pivot(index="ball_mass", columns="model", values="highest_height")
    gain_s = float((piv["high"] - piv["low"]).mean())
    censored = bool(hi[hi.model.isin(["low", "high"])].reached_grid_top.all())
    mh = t.get("matsuoka_highest")
    if mh is not None:
        pm = mh.pivot(index="ball_mass", columns="model", values="highest_height")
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
    value = f"simplified: {_fmt(gain_s)} m{' (both regions reach the top of the height grid)' if censored else ''}; " \
            f"Matsuoka: {_fmt(gain_m)} m" + ("" if mh is not None else " (Matsuoka stage not in this run)")
    c = Claim("C8", "IV.B, Fig. 7-8",
              "high stiffness enlarges the stability region, by about 10 cm (Matsuoka) and over 30 cm (simplified)",
              "mean over ball masses of highest height(K_high) - highest height(K_low)", value, verdict,
              "stability/highest.parquet, Fig. 8" + (", Fig. 7" if mh is not None else ""))
    if verdict != REPRODUCED:
        c.reason = ("the simplified model has no actuator or energy limit (MODEL 5): its amplitude grows with the "
                    "target and its stability does not depend on the height, so stiffness cannot move a limit it "
                    "does not have")
        if np.isfinite(gain_m) and not ok_m:
            c.reason += ("; the Matsuoka loop was calibrated at K_low only (MODEL 8), so at K_high it runs on "
                         "parameters tuned for the other arm" + _floquet_evidence(t.get("matsuoka_floquet")))
        if what_if is not None:
            c.what_if = what_if("c8")
    return c


def _floquet_evidence(floquet):
    """Where the Floquet analysis finds each stiffness's orbit unstable (or none)."""
    if floquet is None or not len(floquet):
        return ""
    parts = []
    for level in ("low", "high"):
        g = floquet[(floquet.model == level) & floquet.found]
        bad = g[~g.stable].target_height
        parts.append(f"{level}: orbit unstable at h_p = {', '.join(_fmt(h) for h in bad)} m" if len(bad)
                     else f"{level}: every orbit found ({len(g)}) stable")
    return " (Floquet multipliers at the default ball, matsuoka/floquet.parquet: " + "; ".join(parts) + ")"


def claim_c9(t, th):
    hi, mh = t.get("stability_highest"), t.get("matsuoka_highest")
    if hi is None or mh is None:
        return Claim("C9", "IV.B", "the Matsuoka loop reaches lower target heights than the simplified model",
                     "", "", NOT_TESTABLE, "stability/highest.parquet, matsuoka/highest.parquet",
                     "the Matsuoka stability-region stage is not in this run")
    s = hi[hi.model.isin(["low", "high"])].groupby("model").highest_height.mean()
    m = mh[mh.model.isin(["low", "high"])].groupby("model").highest_height.mean()
    lower = [(s[k] - m[k] > th["c9_min_difference"]) for k in ("low", "high") if k in m and k in s]
    verdict = REPRODUCED if lower and all(lower) else (PARTLY if any(lower) else NOT_REPRODUCED)
    c = Claim("C9", "IV.B", "the Matsuoka loop reaches lower target heights than the simplified model",
              "mean highest height over ball masses, Matsuoka vs simplified, per stiffness [m]",
              "; ".join(f"{k}: {_fmt(m.get(k, np.nan))} vs {_fmt(s.get(k, np.nan))}" for k in ("low", "high")),
              verdict, "matsuoka/highest.parquet, stability/highest.parquet, Fig. 7-8")
    if verdict != REPRODUCED:
        c.reason = "the Matsuoka loop's calibration (MODEL 8) sets its usable height range"
    return c


# ---------------------------------------------------------------------- what-ifs


def what_if_checks(cfg, jacobian, cache_dir=None):
    """The what-if computations behind the disagreeing claims, by name.

    ``cache_dir`` is the symbolic artifact's cache root (for the C4 study rerun).
    Returns a function ``check(name) -> str`` (a one-sentence result), evaluated lazily.
    """
    from bbstudy.config import merge_config, validate_config
    from bbstudy.studies.sweeps import eigen_sweep_table

    variants = {}

    def variant_ratios():
        """Stiffness ratios of the eigen sweep under the what-if variants (computed once)."""
        if not variants:
            for label, change in (("ball_stiffness_rule: modal", {"impact": {"ball_stiffness_rule": "modal"}}),
                                  ("arm.damping = 1 N s/m", {"arm": {"damping": 1.0}})):
                try:
                    variant = validate_config(merge_config(cfg, change))
                except Exception as exc:  # noqa: BLE001 - an invalid variant is reported, not raised
                    variants[label] = str(exc)
                    continue
                variants[label] = stiffness_ratio(eigen_sweep_table(variant, jacobian=jacobian))
        return variants

    def c5_variants():
        lo_b, hi_b = cfg["claims"]["c5_band"]
        out = []
        for label, r in variant_ratios().items():
            if isinstance(r, str):
                out.append(f"{label}: not run ({r})")
                continue
            x = r.ratio
            out.append(f"{label}: median {_fmt(float(x.median()))}, share in the band "
                       f"{_fmt(float(((x >= lo_b) & (x <= hi_b)).mean()))}, share smaller {_fmt(float((x < 0).mean()))}")
        return "what-if eigen sweeps: " + "; ".join(out)

    def c6_variants():
        limit = cfg["claims"]["c6_mass_limit"]
        out = []
        for label, r in variant_ratios().items():
            if isinstance(r, str):
                out.append(f"{label}: not run ({r})")
                continue
            light, heavy = r[r.ball_mass < limit], r[r.ball_mass >= limit]
            out.append(f"{label}: share destabilised {_fmt(float((light.ratio > 0).mean()))} (light) against "
                       f"{_fmt(float((heavy.ratio > 0).mean()))} (heavier)")
        return "what-if eigen sweeps: " + "; ".join(out)

    def c7_band():
        return limit_case_band_summary(cfg, jacobian)

    def c8_scale():
        from bbstudy.analysis.eigen import analyse
        from bbstudy.analysis.fixed_point import solve_fixed_points
        from bbstudy.model.parameters import control_parameters, impact_parameters

        heights = np.array([0.3, 1.0, 3.0, 10.0])
        parts = []
        for level, k in (("low", cfg["study"]["stiffness_low"]), ("high", cfg["study"]["stiffness_high"])):
            p = impact_parameters(cfg, arm_stiffness=np.full(heights.shape, k))
            c = control_parameters(cfg, target_height=heights)
            fp = solve_fixed_points(p, c)
            rho = analyse(jacobian(fp.state, p, c))["spectral_radius"]
            parts.append(f"{level}: rho = {', '.join(_fmt(x) for x in rho)} and A* = "
                         f"{', '.join(_fmt(x) for x in fp.state[:, 0])} m at h_p = 0.3, 1, 3, 10 m")
        return "what-if: the fixed point's stability across target heights, " + "; ".join(parts)

    def c4_fixed_q(spread=0.01):
        """The same Optuna study with the assumed Q (MODEL 1) pinned to +-1 %."""
        import tempfile
        from pathlib import Path

        from bbstudy.studies import sensitivity as sens

        q = float(cfg["ball"]["quality_factor"])
        band = {"low": q * (1 - spread), "high": q * (1 + spread), "log": False}
        variant = validate_config(merge_config(cfg, {"sensitivity": {"search_space": {"quality_factor": band}}}))
        n = int(variant["sensitivity"]["trials"])
        with tempfile.TemporaryDirectory() as tmp, sens.optuna_quiet():
            spec = sens.StorageSpec("journal", str(Path(tmp) / sens.JOURNAL_FILE))
            sens.run_study(variant, spec, n, cache_dir=cache_dir)
            trials, _ = sens.trials_tables(sens.load_trials(variant, spec))
        ratio = sens.importance_ratio_table(sens.importance_table(trials, variant))
        return (f"the same {n}-trial study with Q pinned to {_fmt(q)} +- {spread:.0%}: importance ratio "
                + ", ".join(f"{r.evaluator} {_fmt(r.ratio)} (lambda rank {int(r.rank_gain)}, stiffness rank "
                            f"{int(r.rank_arm_stiffness)})" for r in ratio.itertuples()))

    table = {"c4": c4_fixed_q, "c5": c5_variants, "c6": c6_variants, "c7": c7_band, "c8": c8_scale}

    def check(name):
        return table[name]()

    return check


def limit_case_band_summary(cfg, jacobian, n_masses=12):
    """Search the narrow band of gains between the two stiffnesses' stability limits.

    For ball masses of the perturbation grid, find by bisection the gain at which the
    perturbed system's fixed point loses stability, for each stiffness; where K_high
    stays stable to a higher gain than K_low, simulate the perturbation at the middle of
    that band and count the paper's limit cases.
    """
    from bbstudy.analysis.eigen import analyse
    from bbstudy.analysis.fixed_point import solve_fixed_points
    from bbstudy.studies.montecarlo import judge, perturbed_runs
    from bbstudy.model.parameters import ControlParameters, impact_parameters
    from bbstudy.studies.sweeps import linear_grid

    per = cfg["perturbation"]
    masses = np.linspace(linear_grid(per["ball_mass"]).min(), linear_grid(per["ball_mass"]).max(), n_masses)
    h = cfg["control"]["target_height"]
    crit = {}
    for level, k in (("low", cfg["study"]["stiffness_low"]), ("high", cfg["study"]["stiffness_high"])):
        p = impact_parameters(cfg, arm_stiffness=np.full(masses.shape, k), ball_mass=masses * per["factor"])
        fp = solve_fixed_points(p, ControlParameters(gain=cfg["control"]["gain"], target_height=np.full(masses.shape, h)))
        lo, hi = np.zeros_like(masses), np.full_like(masses, 2.0)
        for _ in range(40):
            mid = (lo + hi) / 2
            rho = analyse(jacobian(fp.state, p, ControlParameters(gain=mid, target_height=np.full(masses.shape, h))))["spectral_radius"]
            stable = rho < 1
            lo, hi = np.where(stable, mid, lo), np.where(stable, hi, mid)
        crit[level] = np.where(fp.converged, lo, np.nan)
    band = crit["high"] - crit["low"]
    found, tried = 0, 0
    for i, m in enumerate(masses):
        if np.isfinite(band[i]) and band[i] > 0:
            tried += 1
            runs = perturbed_runs(cfg, (crit["high"][i] + crit["low"][i]) / 2, h, m)
            verdicts = {}
            for level, grp in runs.groupby("stiffness_level"):
                apex = grp.apex.to_numpy()[None]
                status = grp.status.to_numpy()[None]
                verdicts[level] = judge(apex, status, h, cfg["success"]["judged"], cfg["success"]["tolerance"])[0][0]
            found += verdicts.get("high") == "success" and verdicts.get("low") != "success"
    return (f"what-if: critical gain of the perturbed system, K_high minus K_low, over {n_masses} masses: "
            f"{_fmt(float(np.nanmin(band)))} to {_fmt(float(np.nanmax(band)))}; K_high stays stable longer at "
            f"{tried} masses; simulating the middle of that band gives {found} limit case(s)")


# ------------------------------------------------------------------------- table


def evaluate_claims(tables, cfg, jacobian=None, cache_dir=None):
    """Every claim's row, from a run's tables.

    Parameters
    ----------
    tables : dict of DataFrame
        ``fig3_differences``, ``phase_plane_fixed_points``, ``eigen_sweep``,
        ``limit_cases``, ``stability_highest``, and when their stages exist
        ``sensitivity_importances``, ``matsuoka_highest``. Missing ones make their claims
        ``not_testable``.
    cfg : dict
        The run's config (thresholds in ``claims``).
    jacobian : callable, optional
        For the what-if checks (``claims.what_if``).
    cache_dir : path-like, optional
        The symbolic artifact's cache root, for the what-if rerun of the Optuna study.

    Returns
    -------
    DataFrame
    """
    th = cfg["claims"]
    wi = what_if_checks(cfg, jacobian, cache_dir) if (th["what_if"] and jacobian is not None) else None
    rows = [claim_c1(tables, th), claim_c2(tables, th), claim_c3(tables, th), claim_c4(tables, th, wi),
            claim_c5(tables, th, wi), claim_c6(tables, th, wi), claim_c7(tables, th, wi), claim_c8(tables, th, wi),
            claim_c9(tables, th)]
    return pd.DataFrame([asdict(r) for r in rows])


def claims_markdown(table, run, config_hash, commit):
    """The claims table as a Markdown section (report and README)."""
    lines = [f"Claims of the paper checked on run `{run}` (config hash `{config_hash[:12]}`, commit `{commit[:12]}`).",
             "Verdicts are computed from the thresholds in `config.yaml` (`claims`), fixed before the numbers.", "",
             "| claim | paper | metric | value | verdict | from |", "|---|---|---|---|---|---|"]
    def cell(text):
        return str(text).replace("|", "\\|")  # a literal | would split the Markdown cell

    for r in table.itertuples():
        lines.append(f"| {r.claim} ({cell(r.section)}) | {cell(r.statement)} | {cell(r.metric)} | {cell(r.value)} | "
                     f"**{r.verdict}** | {cell(r.source)} |")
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
    "fig3_differences": "fig3/differences.parquet",
    "phase_plane_fixed_points": "phase_plane/fixed_points.parquet",
    "eigen_sweep": "eigen/sweep.parquet",
    "limit_cases": "perturbation/limit_cases.parquet",
    "stability_highest": "stability/highest.parquet",
    "sensitivity_importances": "sensitivity/importances.parquet",
    "sensitivity_partial_dependence": "sensitivity/partial_dependence.parquet",
    "matsuoka_highest": "matsuoka/highest.parquet",
    "matsuoka_floquet": "matsuoka/floquet.parquet",
}

README_START = "<!-- claims:start (generated by `bbstudy claims --run default --readme README.md`) -->"
README_END = "<!-- claims:end -->"


def update_readme(readme_text, section):
    """Replace the generated claims section of the README (between the markers)."""
    from bbstudy.claims.findings import replace_block

    return replace_block(readme_text, README_START, README_END, section)
