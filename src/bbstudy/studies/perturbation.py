"""Ball-mass perturbations and the limit-case search (paper Fig. 6, MODEL 7)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from bbstudy.analysis.success import judge
from bbstudy.engines.map import simulate_map, start_state
from bbstudy.model.parameters import control_parameters, impact_parameters
from bbstudy.studies.grids import linear_grid, nominal_velocity, stiffness_levels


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
        frames.append(
            pd.DataFrame(
                {
                    "stiffness_level": level,
                    "stiffness": k,
                    "k": np.arange(per["bounces"]),
                    "apex": run.apex[0],
                    "status": run.status[0].astype(np.int16),
                }
            )
        )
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
        A, xb, vb, xr = start_state(
            np.full(G.shape, s["amplitude"]), np.full(G.shape, s["phase"]), v0, cfg["ball"]["radius"]
        )
        c = control_parameters(cfg, gain=G, target_height=H)
        run = simulate_map(A, xb, vb, xr, per["bounces"], sched(0), c, schedule=sched)
        outcome, worst = judge(run.apex, run.status, H, succ["judged"], succ["tolerance"])
        before = run.apex[:, per["impact"] - succ["judged"] : per["impact"]]
        out[f"outcome_{level}"] = outcome
        out[f"worst_error_{level}"] = worst
        # a diverged run has no judged error: count it as infinitely far
        out[f"judged_error_{level}"] = np.where(np.isfinite(worst), worst, np.inf)
        out[f"settled_before_{level}"] = np.abs(before - H[:, None]).max(axis=1) <= succ["tolerance"]  # NaN: False
    df = pd.DataFrame(out)
    hi_ok, lo_ok = df.outcome_high == "success", df.outcome_low == "success"
    df["case"] = np.select(
        [hi_ok & ~lo_ok, lo_ok & ~hi_ok, hi_ok & lo_ok],
        ["high_returns_low_diverges", "low_returns_high_diverges", "both_return"],
        "both_fail",
    )
    with np.errstate(invalid="ignore"):
        df["closeness"] = np.minimum(df.judged_error_low, 1e3) - np.minimum(df.judged_error_high, 1e3)
    return df
