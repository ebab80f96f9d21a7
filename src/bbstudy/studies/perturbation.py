"""Ball-mass perturbations and the limit-case search (paper Fig. 6, MODEL 7)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from bbstudy.analysis.success import judge
from bbstudy.config import derived_seed
from bbstudy.engines.map import simulate_map, start_state
from bbstudy.model import status as st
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


def perturbed_runs(cfg, gain, target_height, ball_mass, factor=None, phase=None):
    """Apex sequences of both stiffnesses with the perturbation, from one start.

    ``phase`` is the start phase phi_0 [rad] (default: the nominal ``starts.phase``); the
    amplitude is nominal and v_b0 the speed that reaches the target.

    Returns
    -------
    DataFrame
        ``stiffness_level, stiffness, k, apex, status`` for one grid point.
    """
    per = cfg["perturbation"]
    factor = per["factor"] if factor is None else factor
    s = cfg["starts"]
    phase = s["phase"] if phase is None else float(phase)
    frames = []
    for level, k in stiffness_levels(cfg).items():
        v0 = nominal_velocity(cfg, target_height, s["amplitude"], phase)
        A, xb, vb, xr = start_state([s["amplitude"]], [phase], [v0], cfg["ball"]["radius"])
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


def start_phases(cfg, replicates, points):
    """Start phase phi_0 [rad] of every replicate and grid point, (replicates, points).

    Replicate 0 is the nominal ``starts.phase`` (the single start of the pipeline before
    replicates, so its rows are the old table's); replicate ``r >= 1`` draws phi_0 per grid
    point uniformly in nominal +- ``starts.phase_spread`` (clipped to |phi| < pi/2), as the
    stability regions do, seeded by ``derived_seed(cfg, 'perturbation_starts', r)``.
    """
    s = cfg["starts"]
    phi = np.full((replicates, points), float(s["phase"]))
    for r in range(1, replicates):
        rng = np.random.default_rng(derived_seed(cfg, "perturbation_starts", r))
        phi[r] = s["phase"] + rng.uniform(-s["phase_spread"], s["phase_spread"], points)
    return np.clip(phi, -np.pi / 2 + 1e-9, np.pi / 2 - 1e-9)


def settled(apex, status, target_height, impact, judged, tolerance):
    """The last ``judged`` apexes before impact ``impact`` all within ``tolerance`` of the
    target, and the ball still in play then (apex (N, K) [m], status (N, K))."""
    lo = max(impact - judged, 0)
    before = np.abs(apex[:, lo:impact] - np.asarray(target_height, float).reshape(-1, 1))
    with np.errstate(invalid="ignore"):
        # NaN apexes (a failed run) compare False
        return (before <= tolerance).all(axis=1) & (status[:, impact - 1] == st.OK)


def error_grows(apex, status, target_height, impact, judged, tolerance):
    """After impact ``impact``: the ball is lost, or the judged (last ``judged``) apexes
    miss the band and their largest error exceeds that of the ``judged`` apexes right
    after the perturbation (the disturbance did not decay)."""
    err = np.abs(apex - np.asarray(target_height, float).reshape(-1, 1))
    lost = status[:, -1] != st.OK
    with np.errstate(invalid="ignore"):
        late = err[:, -judged:].max(axis=1)
        early = err[:, impact : impact + judged].max(axis=1)
        return lost | ((late > tolerance) & (late > early))


def limit_cases(cfg):
    """Search the perturbation grid (lambda, h_p, m_b) for the cases of Fig. 6, per replicate.

    Every grid point and replicate (``uncertainty.replicates``, starts of
    :func:`start_phases`) runs both stiffnesses with the mass perturbation, judged as in
    MODEL.md 7 over the last bounces; all replicates and points are one batch.

    Returns
    -------
    DataFrame
        Per grid point and ``replicate``: ``start_phase``, outcome and worst judged error of
        each stiffness, and the flags

        * ``settled_high``, ``settled_low``: the arm's judged apexes within tolerance
          before the perturbation impact (:func:`settled`);
        * ``returned_high`` (strict): K_high settled before and within tolerance over the
          judged bounces after; ``diverged_low`` (strict): K_low settled before, and
          afterwards its error grows or the ball is lost (:func:`error_grows`);
        * ``returned_high_lenient``, ``diverged_low_lenient``: the definition before
          K_high succeeds, K_low does not (whatever happened before);
        * ``limit_case_strict`` (both strict flags) and ``limit_case_lenient`` (both
          lenient flags, i.e. ``case == 'high_returns_low_diverges'``);

        ``case`` in {``high_returns_low_diverges`` (the paper's limit case, lenient),
        ``low_returns_high_diverges``, ``both_return``, ``both_fail``}, and
        ``closeness``: how near the point is to being a paper limit case (the low run's
        judged error minus the high run's, larger is closer).
    """
    per, succ = cfg["perturbation"], cfg["success"]
    R = int(cfg["uncertainty"]["replicates"])
    gains = np.asarray(per["gains"], float)
    heights = np.asarray(per["target_heights"], float)
    masses = linear_grid(per["ball_mass"])
    G, H, M = (a.ravel() for a in np.meshgrid(gains, heights, masses, indexing="ij"))
    P = G.size
    phi = start_phases(cfg, R, P).ravel()  # replicate-major: rows r * P ... (r + 1) * P - 1
    G, H, M = np.tile(G, R), np.tile(H, R), np.tile(M, R)
    s = cfg["starts"]
    out = {"gain": G, "target_height": H, "ball_mass": M, "replicate": np.repeat(np.arange(R), P), "start_phase": phi}
    impact, judged, tol = per["impact"], succ["judged"], succ["tolerance"]
    for level, k in stiffness_levels(cfg).items():
        sched = perturbation_schedule(cfg, k, M, per["factor"], impact)
        A0 = np.full(G.shape, s["amplitude"])
        v0 = nominal_velocity(cfg, H, A0, phi)
        A, xb, vb, xr = start_state(A0, phi, v0, cfg["ball"]["radius"])
        c = control_parameters(cfg, gain=G, target_height=H)
        run = simulate_map(A, xb, vb, xr, per["bounces"], sched(0), c, schedule=sched)
        outcome, worst = judge(run.apex, run.status, H, judged, tol)
        out[f"outcome_{level}"] = outcome
        out[f"worst_error_{level}"] = worst
        # a diverged run has no judged error: count it as infinitely far
        out[f"judged_error_{level}"] = np.where(np.isfinite(worst), worst, np.inf)
        out[f"settled_{level}"] = settled(run.apex, run.status, H, impact, judged, tol)
        out[f"grows_{level}"] = error_grows(run.apex, run.status, H, impact, judged, tol)
    df = pd.DataFrame(out)
    hi_ok, lo_ok = df.outcome_high == "success", df.outcome_low == "success"
    df["returned_high"] = df.settled_high & hi_ok
    df["diverged_low"] = df.settled_low & df.grows_low
    df["returned_high_lenient"] = hi_ok
    df["diverged_low_lenient"] = ~lo_ok
    df["limit_case_strict"] = df.returned_high & df.diverged_low
    df["limit_case_lenient"] = df.returned_high_lenient & df.diverged_low_lenient
    df = df.drop(columns=["grows_low", "grows_high"])
    df["case"] = np.select(
        [hi_ok & ~lo_ok, lo_ok & ~hi_ok, hi_ok & lo_ok],
        ["high_returns_low_diverges", "low_returns_high_diverges", "both_return"],
        "both_fail",
    )
    with np.errstate(invalid="ignore"):
        df["closeness"] = np.minimum(df.judged_error_low, 1e3) - np.minimum(df.judged_error_high, 1e3)
    return df
