"""Perturbations, success, and Monte Carlo stability regions (paper IV.A.2, IV.B; MODEL.md 7).

Everything runs on the batched full map (:func:`bbstudy.engines.map.simulate_map`),
vectorised across random starts, target heights and ball masses at once.

* :func:`perturbation_schedule` -- ball mass times a factor from an impact on, with
  ``k_b`` and ``c_b`` recomputed (MODEL.md 2);
* :func:`judge` -- the success criterion: every apex of the last ``judged`` bounces within
  ``tolerance`` of the target; failures keep their reason;
* :func:`stability_region` -- per ball mass and stiffness, the highest target height for
  which at least one of N random starts succeeds; seeds derive from the config seed and
  the ball mass only, so any split into shards gives the same result;
* :func:`limit_cases` -- the Fig. 6 search for cases where, after the perturbation,
  K_high returns and K_low diverges.
"""

from __future__ import annotations

import logging

import numpy as np
import pandas as pd

from bbstudy.model import status as st
from bbstudy.config import derived_seed
from bbstudy.engines.map import simulate_map, start_state
from bbstudy.model.parameters import control_parameters, impact_parameters
from bbstudy.model.restitution import simulate_closed_loop
from bbstudy.studies.sweeps import linear_grid, stiffness_levels

log = logging.getLogger(__name__)

#: outcome of a run that did not fail numerically but missed the target band
OFF_TARGET = "off_target"
OUTCOMES = ("success", OFF_TARGET) + tuple(st.NAMES[c] for c in sorted(st.NAMES) if c != st.OK)


def perturbation_schedule(cfg, arm_stiffness, ball_mass, factor, first_impact):
    """Parameters per cycle: nominal, then ``m_b * factor`` from impact ``first_impact`` on.

    ``schedule(k)`` gives the parameters of the flight after contact ``k`` and of contact
    ``k + 1`` (impact number ``k + 1``). A ``factor`` of 1 returns the very same object
    throughout, so a zero-size perturbation leaves trajectories bit-identical.
    """
    nominal = impact_parameters(cfg, arm_stiffness=arm_stiffness, ball_mass=ball_mass)
    if factor == 1.0:
        return lambda k: nominal
    perturbed = impact_parameters(cfg, arm_stiffness=arm_stiffness, ball_mass=np.asarray(ball_mass) * factor)
    return lambda k: perturbed if k + 1 >= first_impact else nominal


def judge(apex, status, target_height, judged, tolerance):
    """Outcome of each run (MODEL.md 7).

    Parameters
    ----------
    apex, status : ndarray, (N, K)
        Per-bounce apex [m] and status codes.
    target_height : float or ndarray (N,)
    judged : int
        Number of final bounces judged.
    tolerance : float
        [m].

    Returns
    -------
    outcome : ndarray of str, (N,)
        ``success``, ``off_target`` or the status name of the numerical failure.
    worst_error : ndarray, (N,)
        Largest ``|h_a - h_p|`` over the judged bounces [m] (NaN if failed).
    """
    final = status[:, -1]
    err = np.abs(apex[:, -judged:] - np.asarray(target_height, float).reshape(-1, 1))
    worst = err.max(axis=1)
    outcome = np.where(final != st.OK, np.vectorize(st.name, otypes=[object])(final),
                       np.where(worst <= tolerance, "success", OFF_TARGET))
    return outcome.astype(object), np.where(final == st.OK, worst, np.nan)


def random_phases(cfg, ball_mass):
    """The N start phases of one ball mass (seeded by the config seed and the mass)."""
    s = cfg["starts"]
    rng = np.random.default_rng(derived_seed(cfg, "starts", float(ball_mass)))
    phi = s["phase"] + rng.uniform(-s["phase_spread"], s["phase_spread"], s["count"])
    return np.clip(phi, -np.pi / 2 + 1e-9, np.pi / 2 - 1e-9)


def nominal_velocity(cfg, target_height, amplitude, phase):
    """``v_b0 = factor sqrt(2 g (h_p - r - A_0 sin phi_0))`` [m/s] (at least 0.1 m/s)."""
    g, r = cfg["gravity"], cfg["ball"]["radius"]
    rise = np.maximum(np.asarray(target_height) - r - amplitude * np.sin(phase), 0.0)
    return np.maximum(cfg["starts"]["velocity_factor"] * np.sqrt(2 * g * rise), 0.1)


def _runs_for_mass(cfg, ball_mass, heights, arm_stiffness, schedule_factor=1.0, gain=None):
    """All starts x heights of one ball mass and stiffness, as one batch."""
    phi = random_phases(cfg, ball_mass)
    n, H = phi.size, heights.size
    hh = np.repeat(heights, n)
    pp = np.tile(phi, H)
    A0 = np.full(hh.shape, cfg["starts"]["amplitude"])
    v0 = nominal_velocity(cfg, hh, A0, pp)
    A, xb, vb, xr = start_state(A0, pp, v0, cfg["ball"]["radius"])
    c = control_parameters(cfg, gain=gain, target_height=hh)
    per = cfg["perturbation"]
    schedule = perturbation_schedule(cfg, arm_stiffness, ball_mass, schedule_factor, per["impact"])
    run = simulate_map(A, xb, vb, xr, cfg["success"]["bounces"], schedule(0), c, schedule=schedule)
    return hh, pp, run


def stability_region(cfg, ball_masses, include_baseline=True, progress=None):
    """Monte Carlo stability region for some ball masses (one shard).

    Parameters
    ----------
    cfg : dict
    ball_masses : sequence of float
        The shard's masses [kg]; any split of the grid gives the same rows.
    include_baseline : bool
        Also run the instantaneous-restitution baseline (stiffness level ``restitution``).
    progress : callable, optional
        ``progress(done, total)`` after each mass.

    Returns
    -------
    region : DataFrame
        Per (ball_mass, model, target_height): ``starts``, ``successes`` and a count per
        outcome ``n_<outcome>``, and ``success`` (at least one start succeeded).
    highest : DataFrame
        Per (ball_mass, model): ``highest_height`` [m] (NaN if none), ``heights_succeeded``.
    """
    heights = linear_grid(cfg["stability_region"]["target_height"])
    succ = cfg["success"]
    models = list(stiffness_levels(cfg).items())

    def outcomes(m):
        for level, k in models:
            hh, _, run = _runs_for_mass(cfg, m, heights, k)
            yield level, k, hh, judge(run.apex, run.status, hh, succ["judged"], succ["tolerance"])[0]
        if include_baseline:
            phi = random_phases(cfg, m)
            hh = np.repeat(heights, phi.size)
            pp = np.tile(phi, heights.size)
            A0 = np.full(hh.shape, cfg["starts"]["amplitude"])
            c = control_parameters(cfg, target_height=hh)
            apex, status = simulate_closed_loop(A0, pp, nominal_velocity(cfg, hh, A0, pp), succ["bounces"],
                                                cfg["restitution"]["coefficient"], c, cfg["gravity"], cfg["ball"]["radius"])
            yield "restitution", np.nan, hh, judge(apex, status, hh, succ["judged"], succ["tolerance"])[0]

    return region_tables(ball_masses, outcomes, progress)


def region_tables(ball_masses, outcomes, progress=None):
    """The region and highest-height tables of a stability-region sweep.

    Shared by the simplified model (:func:`stability_region`) and the Matsuoka loop
    (:func:`bbstudy.studies.calibration.stability_region`), which differ only in how they
    simulate.

    Parameters
    ----------
    ball_masses : sequence of float
        [kg].
    outcomes : callable
        ``outcomes(ball_mass)`` yields ``(level, stiffness, heights, outcome)`` per
        stiffness level: the target height [m] and outcome name of every run.
    progress : callable, optional
        ``progress(done, total)`` after each mass.

    Returns
    -------
    region, highest : DataFrame
        As :func:`stability_region` returns them.
    """
    rows = []
    for i, m in enumerate(ball_masses):
        rows += [_count(m, level, k, hh, outcome) for level, k, hh, outcome in outcomes(m)]
        if progress:
            progress(i + 1, len(ball_masses))
    region = pd.concat(rows, ignore_index=True)
    return region, highest_heights(region)


def _count(mass, level, stiffness, heights, outcome):
    df = pd.DataFrame({"target_height": heights, "outcome": outcome})
    counts = pd.crosstab(df.target_height, df.outcome).reindex(columns=list(OUTCOMES), fill_value=0)
    counts.columns = [f"n_{c}" for c in counts.columns]
    counts = counts.reset_index()
    counts.insert(0, "stiffness", stiffness)
    counts.insert(0, "model", level)
    counts.insert(0, "ball_mass", float(mass))
    counts["starts"] = counts[[c for c in counts.columns if c.startswith("n_")]].sum(axis=1)
    counts["successes"] = counts["n_success"]
    counts["success"] = counts["successes"] > 0
    return counts


def highest_heights(region):
    """Highest target height with at least one success, per ball mass and model."""
    def summary(g):
        ok = g[g.success]
        return pd.Series({
            "stiffness": g.stiffness.iloc[0],
            "highest_height": ok.target_height.max() if len(ok) else np.nan,
            "heights_succeeded": int(len(ok)),
            "heights_tried": int(len(g)),
            # the region reaches the top of the grid: the true limit is higher (censored)
            "reached_grid_top": bool(len(ok) and ok.target_height.max() >= g.target_height.max()),
        })
    out = region.groupby(["ball_mass", "model"], sort=True).apply(summary, include_groups=False)
    return out.reset_index()


def theory_against_simulation(cfg, region, eigen_table):
    """Fixed-point spectral radius next to the Monte Carlo verdict, on the same grid.

    Parameters
    ----------
    region : DataFrame
        From :func:`stability_region` (compliant models only are compared).
    eigen_table : DataFrame
        Columns ``ball_mass, stiffness_level, target_height, spectral_radius, converged``
        on the same grid (:func:`theory_grid`).

    Returns
    -------
    DataFrame
        Per grid point: both verdicts and ``agreement`` in {``both_stable``,
        ``both_unstable``, ``stable_but_basin_missed``, ``unstable_but_succeeded``,
        ``no_fixed_point_but_succeeded``, ``no_fixed_point_and_failed``}.
    """
    mc = region[region.model != "restitution"].rename(columns={"model": "stiffness_level"})
    keys = ["ball_mass", "stiffness_level", "target_height"]
    theory = eigen_table[keys + ["spectral_radius", "converged", "reason"]].copy()
    for df in (mc, theory):
        df["ball_mass"] = df["ball_mass"].round(12)
        df["target_height"] = df["target_height"].round(12)
    joined = mc.merge(theory, on=keys, how="left", validate="one_to_one")
    stable = joined.converged & (joined.spectral_radius < 1.0)
    succ = joined.success
    joined["theory_stable"] = stable
    joined["agreement"] = np.select(
        [joined.converged & stable & succ, joined.converged & ~stable & ~succ,
         joined.converged & stable & ~succ, joined.converged & ~stable & succ, ~joined.converged & succ],
        ["both_stable", "both_unstable", "stable_but_basin_missed", "unstable_but_succeeded",
         "no_fixed_point_but_succeeded"],
        default="no_fixed_point_and_failed",
    )
    return joined[keys + ["stiffness", "spectral_radius", "converged", "reason", "theory_stable",
                          "successes", "starts", "success", "agreement"]]


def theory_grid(cfg, jacobian):
    """Spectral radius at the fixed point on the stability-region grid (config gain)."""
    from bbstudy.analysis.eigen import analyse
    from bbstudy.analysis.fixed_point import solve_along
    from bbstudy.model.parameters import ControlParameters

    masses = linear_grid(cfg["stability_region"]["ball_mass"])
    heights = linear_grid(cfg["stability_region"]["target_height"])
    frames = []
    for level, k in stiffness_levels(cfg).items():
        ps = [impact_parameters(cfg, arm_stiffness=k, ball_mass=np.full(heights.shape, m)) for m in masses]
        cs = [ControlParameters(gain=cfg["control"]["gain"], target_height=heights) for _ in masses]
        for m, p, c, fp in zip(masses, ps, cs, solve_along(ps, cs)):
            radius = analyse(jacobian(fp.state, p, c))["spectral_radius"]
            frames.append(pd.DataFrame({"ball_mass": m, "stiffness_level": level, "target_height": heights,
                                        "spectral_radius": np.where(fp.converged, radius, np.nan),
                                        "converged": fp.converged, "reason": fp.reason.astype(str)}))
    return pd.concat(frames, ignore_index=True)


def perturbed_runs(cfg, gain, target_height, ball_mass, factor=None):
    """Apex sequences of both stiffnesses with the perturbation, from the nominal start.

    Returns
    -------
    DataFrame
        ``stiffness_level, stiffness, k, apex, status`` for one grid point.
    """
    per = cfg["perturbation"]
    factor = per["factor"] if factor is None else factor
    s = cfg["starts"]
    frames = []
    for level, k in stiffness_levels(cfg).items():
        v0 = nominal_velocity(cfg, target_height, s["amplitude"], s["phase"])
        A, xb, vb, xr = start_state([s["amplitude"]], [s["phase"]], [v0], cfg["ball"]["radius"])
        sched = perturbation_schedule(cfg, k, ball_mass, factor, per["impact"])
        c = control_parameters(cfg, gain=gain, target_height=target_height)
        run = simulate_map(A, xb, vb, xr, per["bounces"], sched(0), c, schedule=sched)
        frames.append(pd.DataFrame({"stiffness_level": level, "stiffness": k, "k": np.arange(per["bounces"]),
                                    "apex": run.apex[0], "status": run.status[0].astype(np.int16)}))
    return pd.concat(frames, ignore_index=True)


def limit_cases(cfg):
    """Search the perturbation grid (lambda, h_p, m_b) for the cases of Fig. 6.

    Every grid point runs both stiffnesses from the nominal start, with the mass
    perturbation, judged as in MODEL.md 7 over the last bounces.

    Returns
    -------
    DataFrame
        Per grid point: outcome and worst judged error of each stiffness, the maximum
        apex error before the perturbation, and ``case`` in {``high_returns_low_diverges``
        (the paper's limit case), ``low_returns_high_diverges``, ``both_return``,
        ``both_fail``}, plus ``closeness``: how near the point is to being a paper limit case
        (the low run's judged error minus the high run's, larger is closer).
    """
    per, succ = cfg["perturbation"], cfg["success"]
    gains = np.asarray(per["gains"], float)
    heights = np.asarray(per["target_heights"], float)
    masses = linear_grid(per["ball_mass"])
    G, H, M = (a.ravel() for a in np.meshgrid(gains, heights, masses, indexing="ij"))
    s = cfg["starts"]
    out = {"gain": G, "target_height": H, "ball_mass": M}
    for level, k in stiffness_levels(cfg).items():
        sched = perturbation_schedule(cfg, k, M, per["factor"], per["impact"])
        v0 = nominal_velocity(cfg, H, s["amplitude"], s["phase"])
        A, xb, vb, xr = start_state(np.full(G.shape, s["amplitude"]), np.full(G.shape, s["phase"]), v0,
                                    cfg["ball"]["radius"])
        c = control_parameters(cfg, gain=G, target_height=H)
        run = simulate_map(A, xb, vb, xr, per["bounces"], sched(0), c, schedule=sched)
        outcome, worst = judge(run.apex, run.status, H, succ["judged"], succ["tolerance"])
        before = run.apex[:, per["impact"] - succ["judged"]:per["impact"]]
        out[f"outcome_{level}"] = outcome
        out[f"worst_error_{level}"] = worst
        # a diverged run has no judged error: count it as infinitely far
        out[f"judged_error_{level}"] = np.where(np.isfinite(worst), worst, np.inf)
        out[f"settled_before_{level}"] = np.abs(before - H[:, None]).max(axis=1) <= succ["tolerance"]  # NaN: False
    df = pd.DataFrame(out)
    hi_ok, lo_ok = df.outcome_high == "success", df.outcome_low == "success"
    df["case"] = np.select([hi_ok & ~lo_ok, lo_ok & ~hi_ok, hi_ok & lo_ok],
                           ["high_returns_low_diverges", "low_returns_high_diverges", "both_return"], "both_fail")
    with np.errstate(invalid="ignore"):
        df["closeness"] = np.minimum(df.judged_error_low, 1e3) - np.minimum(df.judged_error_high, 1e3)
    return df
