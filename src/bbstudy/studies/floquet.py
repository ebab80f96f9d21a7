"""Floquet multipliers of the Matsuoka loop along target heights, against the simplified map.
(Against the Monte Carlo region: :func:`bbstudy.studies.region_summaries.floquet_against_monte_carlo`.)"""

from __future__ import annotations

import numpy as np
import pandas as pd

from bbstudy.analysis.eigen import analyse, reduced_jacobian_fd
from bbstudy.analysis.fixed_point import solve_fixed_points
from bbstudy.analysis.floquet import floquet_analysis
from bbstudy.engines.fast import NY
from bbstudy.model.matsuoka import matsuoka_impact, matsuoka_parameters
from bbstudy.model.parameters import ControlParameters
from bbstudy.studies.grids import linear_grid, random_releases, stiffness_levels


def simplified_eigenvalues(cfg, arm_stiffness, ball_mass, target_height, gain=None):
    """Reduced-map eigenvalues of the simplified model (MODEL 5) at the same point, with the
    Matsuoka loop's physics (:func:`bbstudy.model.matsuoka.matsuoka_impact`: the arm's
    damping rule and law in force, MODEL 9's simplified-only options left at their
    defaults, the racket reset and no actuator cap), which is all the Floquet stage's
    config slice holds (``bbstudy.config.stages``)."""

    p = matsuoka_impact(cfg, arm_stiffness=arm_stiffness, ball_mass=ball_mass)
    gain = cfg["control"]["gain"] if gain is None else gain
    c = ControlParameters(gain=gain, target_height=target_height)
    fp = solve_fixed_points(p, c)
    if not fp.converged[0]:
        return None
    a = analyse(reduced_jacobian_fd(fp.state, p, c))
    return a["eigenvalues"][0]


def floquet_table(cfg, progress=None):
    """Multipliers at K_low and K_high, default ball, along ``matsuoka.floquet.target_heights``
    (the default target included), beside the simplified map's eigenvalues.

    Returns ``(summary, eigen)``: one summary row per (stiffness level, target height),
    and one row per eigenvalue (model ``matsuoka`` or ``simplified``, index, re, im, abs).
    The orbit is sought from the nominal release, then from the Monte Carlo's random
    releases of the Fig. 7 grid mass nearest the default ball (``derived_seed(cfg,
    'matsuoka_starts', m)``), the first
    that warms up onto an orbit Newton closes (``releases_tried``). One not found from any
    of them is a row with ``found`` False and the last ``reason``, never dropped.
    """
    fq = cfg["matsuoka"]["floquet"]
    default_target = float(cfg["control"]["target_height"])
    heights = sorted({default_target, *map(float, fq["target_heights"])})
    cases = [(level, k, h) for level, k in stiffness_levels(cfg).items() for h in heights]
    releases = _floquet_releases(cfg)
    summary, eig = [], []
    if progress:
        progress(0, len(cases))
    for i, (level, k, h) in enumerate(cases):
        r, tried = _first_orbit(cfg, level, k, h, releases)
        simp = simplified_eigenvalues(cfg, k, cfg["ball"]["mass"], h)
        summary.append(_summary_row(cfg, level, k, h, h == default_target, r, tried, simp))
        point = {"stiffness_level": level, "stiffness": k, "target_height": h}
        eig += _eigen_rows("matsuoka", point, r.get("multipliers", []))
        eig += _eigen_rows("simplified", point, [] if simp is None else simp)
        if progress:
            progress(i + 1, len(cases))
    return pd.DataFrame(summary), pd.DataFrame(eig)


def _floquet_releases(cfg):
    """The orbit's basin to try: the nominal release first, then the Monte Carlo's own
    random releases (Fig. 7) of the grid mass nearest the default ball (seeded by it)."""
    start = cfg["matsuoka"]["start"]
    grid = linear_grid(cfg["matsuoka"]["stability_region"]["ball_mass"])
    m_grid = float(grid[np.argmin(np.abs(grid - cfg["ball"]["mass"]))])
    x_r, v_r = random_releases(cfg, "matsuoka_starts", m_grid, int(start["count"]))
    return [(start["ball_height"], start["ball_velocity"]), *zip(x_r, v_r, strict=True)]


def _first_orbit(cfg, level, k, h, releases):
    """The Floquet analysis from the first release that warms up onto an orbit Newton
    closes (or the last one's failure), and how many releases were tried."""
    fq = cfg["matsuoka"]["floquet"]
    mp = matsuoka_parameters(cfg, level=level, target_height=h)
    impact = matsuoka_impact(cfg, arm_stiffness=k)
    for tried, (x0, v0) in enumerate(releases, start=1):  # noqa: B007  # `tried` is read after the loop
        r = floquet_analysis(
            mp,
            impact,
            float(x0),
            float(v0),
            fq["fd_step"],
            fq["newton_tol"],
            fq["warmup_bounces"],
            cfg["simulation"]["contact_end"],
            cfg["matsuoka"]["engine"],
        )
        if r["found"]:
            break
    return r, tried


def _summary_row(cfg, level, k, h, default_target, r, tried, simp):
    fq = cfg["matsuoka"]["floquet"]
    return {
        "stiffness_level": level,
        "stiffness": k,
        "ball_mass": cfg["ball"]["mass"],
        "target_height": h,
        "default_target": default_target,
        "found": r["found"],
        "reason": r["reason"] if r["found"] else f"{r['reason']} (all {tried} releases)",
        "releases_tried": tried,
        "residual": r.get("residual", np.nan),
        "newton_iterations": r.get("iterations", -1),
        "spectral_radius": r.get("spectral_radius", np.nan),
        "stable": r.get("stable", False),
        "fd_step": fq["fd_step"],
        "step_halving_difference": r.get("step_difference", np.nan),
        "simplified_spectral_radius": np.nan if simp is None else float(np.abs(simp).max()),
        "apex": float(r["z"][0]) if "z" in r else np.nan,
        "tonic": float(r["z"][NY - 1]) if "z" in r else np.nan,
    }


def _eigen_rows(model, point, values):
    return [
        {"model": model, **point, "index": j, "re": e.real, "im": e.imag, "abs": abs(e)} for j, e in enumerate(values)
    ]
