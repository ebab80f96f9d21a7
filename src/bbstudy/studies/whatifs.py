"""What-if checks behind the claims: small computations that test a disagreement's reason.

A study: they recompute physics, so they live here and run in their own cached rule
(``claims_what_ifs``, :func:`what_if_table`), and the claims, which read tables only,
read their table; changing a verdict threshold reruns only the verdicts.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

from bbstudy.analysis.eigen import analyse
from bbstudy.analysis.fixed_point import solve_fixed_points
from bbstudy.analysis.success import judge
from bbstudy.config import merge_config, validate_config
from bbstudy.io.text import number as _fmt
from bbstudy.model.parameters import (
    control_parameters,
    impact_parameters,
)
from bbstudy.studies import sensitivity as sens
from bbstudy.studies.grids import linear_grid
from bbstudy.studies.perturbation import perturbed_runs
from bbstudy.studies.sweep_tables import stiffness_ratio
from bbstudy.studies.sweeps import eigen_sweep_table

#: the claims that have a what-if check
WHAT_IF_CLAIMS = ("C4", "C5", "C6", "C7", "C8")
__all__ = ["WHAT_IF_CLAIMS", "limit_case_band_summary", "what_if_checks", "what_if_table"]


def _variant_ratios(cfg, jacobian):
    """Stiffness ratios of the eigen sweep under the what-if variants (an invalid
    variant's error text in place of its ratios)."""
    variants: dict[str, pd.DataFrame | str] = {}
    for label, change in (
        ("ball_stiffness_rule: modal", {"impact": {"ball_stiffness_rule": "modal"}}),
        ("arm.damping = 1 N s/m", {"arm": {"damping": 1.0}}),
    ):
        try:
            variant = validate_config(merge_config(cfg, change))
        except Exception as exc:  # noqa: BLE001 - an invalid variant is reported, not raised
            variants[label] = str(exc)
            continue
        variants[label] = stiffness_ratio(eigen_sweep_table(variant, jacobian=jacobian)).dropna()
    return variants


def _c5_variants(cfg, variants):
    lo_b, hi_b = cfg["claims"]["c5_band"]
    out = []
    for label, r in variants.items():
        if isinstance(r, str):
            out.append(f"{label}: not run ({r})")
            continue
        x = r.ratio
        out.append(
            f"{label}: median {_fmt(float(x.median()))}, share in the band "
            f"{_fmt(float(((x >= lo_b) & (x <= hi_b)).mean()))}, share smaller {_fmt(float((x < 0).mean()))}"
        )
    return "what-if eigen sweeps: " + "; ".join(out)


def _c6_variants(cfg, variants):
    limit = cfg["claims"]["c6_mass_limit"]
    out = []
    for label, r in variants.items():
        if isinstance(r, str):
            out.append(f"{label}: not run ({r})")
            continue
        light, heavy = r[r.ball_mass < limit], r[r.ball_mass >= limit]
        out.append(
            f"{label}: share destabilised {_fmt(float((light.ratio > 0).mean()))} (light) against "
            f"{_fmt(float((heavy.ratio > 0).mean()))} (heavier)"
        )
    return "what-if eigen sweeps: " + "; ".join(out)


def _c8_scale(cfg, jacobian):
    heights = np.array([0.3, 1.0, 3.0, 10.0])
    parts = []
    for level, k in (("low", cfg["study"]["stiffness_low"]), ("high", cfg["study"]["stiffness_high"])):
        p = impact_parameters(cfg, arm_stiffness=np.full(heights.shape, k))
        c = control_parameters(cfg, target_height=heights)
        fp = solve_fixed_points(p, c)
        rho = analyse(jacobian(fp.state, p, c))["spectral_radius"]
        parts.append(
            f"{level}: rho = {', '.join(_fmt(x) for x in rho)} and A* = "
            f"{', '.join(_fmt(x) for x in fp.state[:, 0])} m at h_p = 0.3, 1, 3, 10 m"
        )
    return "what-if: the fixed point's stability across target heights, " + "; ".join(parts)


def _c4_fixed_q(cfg, cache_dir, spread=0.01):
    """The same Optuna study with the assumed Q (MODEL 1) pinned to +-1 %."""
    q = float(cfg["ball"]["quality_factor"])
    band = {"low": q * (1 - spread), "high": q * (1 + spread), "log": False}
    variant = validate_config(merge_config(cfg, {"sensitivity": {"search_space": {"quality_factor": band}}}))
    n = int(variant["sensitivity"]["trials"])
    with tempfile.TemporaryDirectory() as tmp, sens.optuna_quiet():
        spec = sens.StorageSpec("journal", str(Path(tmp) / sens.JOURNAL_FILE))
        sens.run_study(variant, spec, n, cache_dir=cache_dir)
        trials, _ = sens.trials_tables(sens.load_trials(variant, spec))
    ratio = sens.importance_ratio_table(sens.importance_table(trials, variant))
    return f"the same {n}-trial study with Q pinned to {_fmt(q)} +- {spread:.0%}: importance ratio " + ", ".join(
        f"{r.evaluator} {_fmt(r.ratio)} (lambda rank {int(r.rank_gain)}, stiffness rank {int(r.rank_arm_stiffness)})"
        for r in ratio.itertuples()
    )


def what_if_checks(cfg, jacobian, cache_dir=None):
    """The what-if computations behind the disagreeing claims, by name.

    ``cache_dir`` is the symbolic artifact's cache root (for the C4 study rerun).
    Returns a function ``check(name) -> str`` (a one-sentence result), evaluated lazily;
    the variants' eigen sweeps, which C5 and C6 share, are computed once.
    """
    variants: dict[str, pd.DataFrame | str] = {}

    def shared_variants():
        if not variants:
            variants.update(_variant_ratios(cfg, jacobian))
        return variants

    table = {
        "C4": lambda: _c4_fixed_q(cfg, cache_dir),
        "C5": lambda: _c5_variants(cfg, shared_variants()),
        "C6": lambda: _c6_variants(cfg, shared_variants()),
        "C7": lambda: limit_case_band_summary(cfg, jacobian),
        "C8": lambda: _c8_scale(cfg, jacobian),
    }

    def check(name):
        return table[name.upper()]()

    return check


def what_if_table(cfg, jacobian, cache_dir=None):
    """Every what-if check's one-sentence result: a table ``claim, what_if`` (empty when
    ``claims.what_if`` is off)."""
    if not cfg["claims"]["what_if"]:
        return pd.DataFrame({"claim": pd.Series(dtype=str), "what_if": pd.Series(dtype=str)})
    check = what_if_checks(cfg, jacobian, cache_dir)
    return pd.DataFrame({"claim": list(WHAT_IF_CLAIMS), "what_if": [check(name) for name in WHAT_IF_CLAIMS]})


def limit_case_band_summary(cfg, jacobian, n_masses=12):
    """Search the narrow band of gains between the two stiffnesses' stability limits.

    For ball masses of the perturbation grid, find by bisection the gain at which the
    perturbed system's fixed point loses stability, for each stiffness; where K_high
    stays stable to a higher gain than K_low, simulate the perturbation at the middle of
    that band and count the paper's limit cases.
    """

    per = cfg["perturbation"]
    masses = np.linspace(linear_grid(per["ball_mass"]).min(), linear_grid(per["ball_mass"]).max(), n_masses)
    h = cfg["control"]["target_height"]
    crit = {}
    for level, k in (("low", cfg["study"]["stiffness_low"]), ("high", cfg["study"]["stiffness_high"])):
        p = impact_parameters(cfg, arm_stiffness=np.full(masses.shape, k), ball_mass=masses * per["factor"])
        fp = solve_fixed_points(p, control_parameters(cfg, target_height=np.full(masses.shape, h)))
        lo, hi = np.zeros_like(masses), np.full_like(masses, 2.0)
        for _ in range(40):
            mid = (lo + hi) / 2
            rho = analyse(
                jacobian(fp.state, p, control_parameters(cfg, gain=mid, target_height=np.full(masses.shape, h)))
            )["spectral_radius"]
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
    return (
        f"what-if: critical gain of the perturbed system, K_high minus K_low, over {n_masses} masses: "
        f"{_fmt(float(np.nanmin(band)))} to {_fmt(float(np.nanmax(band)))}; K_high stays stable longer at "
        f"{tried} masses; simulating the middle of that band gives {found} limit case(s)"
    )
