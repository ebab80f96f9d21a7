"""The Matsuoka closed loop (MODEL.md 8): CPG, arm decomposition, fast integrator, Floquet."""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from bbstudy.config import load_config
from bbstudy.analysis.success import judge
from bbstudy.engines.ode import apex_series, simulate_matsuoka
from bbstudy.model.matsuoka import cpg_constants, cpg_rhs, measure_cpg, oscillates, params_from_config


def _cfg():
    return load_config()


# --------------------------------------------------------------------------- CPG


def test_cpg_period_scales_with_tau_and_amplitude_with_c():
    ref_p, ref_a = measure_cpg(0.1, 1.0, 2.5, 2.5, 2.5)
    for tau, c in ((0.05, 1.0), (0.2, 1.0), (0.1, 0.3), (0.07, 2.0)):
        p, a = measure_cpg(tau, c, 2.5, 2.5, 2.5)
        assert abs(p / tau - ref_p / 0.1) <= 1e-3 * (ref_p / 0.1)
        assert abs(a / c - ref_a / 1.0) <= 1e-3 * ref_a


def test_cpg_constants_match_model8():
    P, a = cpg_constants(2.5, 2.5, 2.5)
    assert abs(P - 10.03) < 0.01
    assert abs(a - 0.501) < 0.001


@pytest.mark.parametrize("w", [1.0, 1.3, 1.6, 2.5, 3.3, 3.7, 4.5])
def test_cpg_oscillates_only_inside_matsuoka_condition(w):
    # tau'/tau = 2.5, beta = 2.5: oscillation for 1.4 < w < 3.5
    period, amp = measure_cpg(0.1, 1.0, 2.5, 2.5, w)
    if oscillates(2.5, 2.5, w):
        assert np.isfinite(period) and amp > 0.1
    else:
        assert np.isnan(period) and amp == 0.0


# ------------------------------------------------------------- arm decomposition


def _undecomposed(mp, impact, s0, x_b0, v_b0, t0, t_end, c, tau):
    """Direct DOP853 integration of the arm without the x_u + e decomposition.

    State (x_b, v_b, u1, u2, v1, v2, x_u, v_u, x_r, v_r). The arm (MODEL 8)::

        m_r x_r'' = -K_low (x_u - G zeta) - k(t) (x_r - x_u) - c_r x_r' + F [contact]

    with k = k_r in contact and K_low in flight (schedule 'contact'); in flight this is the
    plain arm m_r x_r'' = -K_low (x_r - G zeta) - c_r x_r'. The laws are off (lambda = 0,
    fixed period), so only the contact events matter.
    """
    g, r = impact.gravity, impact.ball_radius
    m_r, c_r, k_r, K = impact.racket_mass, impact.arm_damping, impact.arm_stiffness, mp.filter_stiffness
    k_b, c_b, m_b = impact.ball_stiffness, impact.ball_damping, impact.ball_mass

    def rhs(t, y, contact):
        x_b, v_b, u1, u2, v1, v2, x_u, v_u, x_r, v_r = y
        s1 = mp.coupling_gain * v_b / np.sqrt(2 * g * mp.target_height)
        d, zeta = cpg_rhs(u1, u2, v1, v2, c, tau, mp.tau_ratio, mp.beta, mp.w, s1, -s1)
        F = (k_b * (x_b - x_r - r) + c_b * (v_b - v_r)) if contact else 0.0
        k = k_r if contact else K
        a_r = (-K * (x_u - mp.arm_gain * zeta) - k * (x_r - x_u) - c_r * v_r + F) / m_r
        a_u = (-K * (x_u - mp.arm_gain * zeta) - c_r * v_u) / m_r
        return [v_b, -g - F / m_b, *d, v_u, a_u, v_r, a_r]

    def gap(t, y, contact):
        return y[0] - r - y[8]

    y = np.array([x_b0, v_b0, *s0[:6], s0[4] + s0[6], s0[5] + s0[7]], float)
    t, contact, pieces = t0, False, []
    while t < t_end:
        def ev(tt, yy, contact):
            return gap(tt, yy, contact)

        ev.terminal, ev.direction = True, (1 if contact else -1)
        sol = solve_ivp(rhs, (t, t_end), y, method="DOP853", rtol=1e-12, atol=1e-12, events=ev,
                        dense_output=True, args=(contact,))
        pieces.append((t, sol.t[-1], sol.sol))
        if sol.status == 1:
            t, y, contact = float(sol.t_events[0][0]), sol.y_events[0][0].copy(), not contact
        else:
            break
    return pieces


def test_racket_is_reference_plus_deviation_against_undecomposed_arm():
    cfg = _cfg()
    mp, impact = params_from_config(cfg, arm_stiffness=cfg["study"]["stiffness_high"], law_gain=0.0,
                                    period_law="fixed", coupling_gain=0.3)
    rate = 1000.0
    run, gen = simulate_matsuoka(mp, impact, 0.5, 0.2, 4, sample_rate=rate)
    tr = run.trajectory
    assert tr["in_contact"].any() and (~tr["in_contact"]).any()
    s0 = gen.initial_states()
    pieces = _undecomposed(mp, impact, s0, 0.5, 0.2, mp.warmup, tr["t"][-1], gen.tonic, gen.tau)
    assert len(pieces) >= 6  # flights and contacts
    t = tr["t"]
    xr, xb = np.full(t.size, np.nan), np.full(t.size, np.nan)
    for a, b, sol in pieces:
        m = (t >= a) & (t <= b)
        Y = sol(t[m])
        xr[m], xb[m] = Y[8], Y[0]
    # away from the event instants (where a sample may fall on either side)
    far = np.ones(t.size, bool)
    for e in tr["events"]:
        if e["kind"] in ("contact_start", "contact_end"):
            far &= np.abs(t - e["t"]) > 2e-3
    assert np.max(np.abs(tr["x_r"][far] - xr[far])) < 1e-8
    assert np.max(np.abs(tr["x_b"][far] - xb[far])) < 1e-8
    # and the racket in flight is the reference plus the decaying deviation
    dev = tr["cpg"]["deviation"]
    fl = ~tr["in_contact"] & np.isfinite(dev)
    assert np.max(np.abs(tr["x_r"][fl] - (tr["x_u"][fl] + dev[fl]))) < 1e-12


# ------------------------------------------------------------- fast integrator


def _reference_apex(args):
    cfg, x0, v0, tol = args
    mp, impact = params_from_config(cfg)
    run, _ = simulate_matsuoka(mp, impact, x0, v0, cfg["success"]["bounces"], rtol=tol, atol=tol)
    return apex_series(run, cfg["success"]["bounces"])


def _both_engines(cfg, x0, v0, tol):
    from bbstudy.engines.fast import run_starts

    mp, impact = params_from_config(cfg)
    fast = run_starts(mp, impact, x0, v0, cfg["success"]["bounces"], rtol=tol, atol=tol)
    with ProcessPoolExecutor(2) as pool:
        ref = list(pool.map(_reference_apex, [(cfg, a, b, tol) for a, b in zip(x0, v0)]))
    apex = np.array([r[0] for r in ref])
    status = np.array([r[1] for r in ref])
    succ, h = cfg["success"], cfg["control"]["target_height"]
    o_ref, _ = judge(apex, status, h, succ["judged"], succ["tolerance"])
    o_fast, _ = judge(fast.apex, fast.status, h, succ["judged"], succ["tolerance"])
    return apex, fast.apex, o_ref, o_fast


def test_fast_integrator_matches_dop853_reference_on_20_random_starts():
    cfg = _cfg()
    st = cfg["matsuoka"]["start"]
    rng = np.random.default_rng(12345)
    x0 = st["ball_height"] + rng.uniform(-st["height_spread"], st["height_spread"], 20)
    v0 = st["ball_velocity"] + rng.uniform(-st["velocity_spread"], st["velocity_spread"], 20)
    # At the sweeps' tolerance (simulation.rtol, atol): the same verdict for every start.
    sim = cfg["simulation"]
    _, _, o_ref, o_fast = _both_engines(cfg, x0, v0, sim["rtol"])
    assert sim["rtol"] == sim["atol"]
    assert list(o_ref) == list(o_fast)
    # The apex heights to 1e-6 m over every bounce of every succeeding start, both at
    # 1e-13: at 1e-12 one start's transient amplifies round-off ~5x per bounce before
    # the orbit contracts, and there the reference itself moves by more than 1e-6 m
    # when its own tolerance is tightened, so it is not a 1e-6 m reference.
    apex, fast, o_ref, o_fast = _both_engines(cfg, x0, v0, 1e-13)
    assert list(o_ref) == list(o_fast)
    ok = o_ref == "success"
    assert ok.sum() >= 10  # the calibrated loop succeeds from most starts
    # a flight without an apex (a release moving down; a ball hit again while still
    # rising) has NaN: the same flights in both
    assert np.array_equal(np.isnan(apex[ok]), np.isnan(fast[ok]))
    assert np.isfinite(apex[ok][:, -cfg["success"]["judged"]:]).all()
    diff = np.nanmax(np.abs(apex[ok] - fast[ok]), axis=1)
    assert diff.max() < 1e-6, diff


# ------------------------------------------------------------- stability region


def test_matsuoka_stability_region_does_not_depend_on_the_shards():
    from bbstudy.studies.montecarlo import matsuoka_stability_region as stability_region

    cfg = _cfg()
    cfg["matsuoka"]["stability_region"]["target_height"] = {"start": 0.3, "stop": 0.9, "num": 3}
    cfg["matsuoka"]["start"]["count"] = 3
    masses = [0.02, 0.05, 0.1]
    whole, high = stability_region(cfg, masses)
    parts = [stability_region(cfg, [m])[0] for m in masses]
    import pandas as pd

    split = pd.concat(parts, ignore_index=True)
    pd.testing.assert_frame_equal(whole.reset_index(drop=True), split)
    assert set(high.stiffness_level) == {"low", "high"} and len(high) == 6
    assert (whole.starts == 3).all()


# ---------------------------------------------------------------------- Floquet


def test_floquet_multipliers_inside_unit_circle_where_the_simulation_succeeds():
    from bbstudy.analysis.floquet import floquet_analysis
    from bbstudy.engines.fast import run_starts

    cfg = _cfg()
    fq, start = cfg["matsuoka"]["floquet"], cfg["matsuoka"]["start"]
    mp, impact = params_from_config(cfg)
    runs = run_starts(mp, impact, [start["ball_height"]], [start["ball_velocity"]], cfg["success"]["bounces"])
    succ = cfg["success"]
    outcome, _ = judge(runs.apex, runs.status, cfg["control"]["target_height"], succ["judged"], succ["tolerance"])
    assert outcome[0] == "success"
    r = floquet_analysis(mp, impact, start["ball_height"], start["ball_velocity"], fq["fd_step"], fq["newton_tol"],
                         fq["warmup_bounces"])
    assert r["found"], r["reason"]
    assert r["residual"] <= 1e-9
    assert np.all(np.abs(r["multipliers"]) < 1.0)
    # the periodic orbit's apex is the target (the amplitude law's fixed point)
    assert abs(r["z"][0] - cfg["control"]["target_height"]) < 1e-9
    # the FD step is resolved: halving it moves the multipliers by far less than their
    # distance to the unit circle, so the verdict does not depend on the step
    assert r["step_difference"] < 0.1 * (1.0 - r["spectral_radius"])


# -------------------------------------------------------------------------- MCAP


def test_mcap_log_has_cpg_channel(tmp_path):
    from bbstudy.io.mcap_log import read_mcap_summary, write_trajectories_mcap
    from bbstudy.studies.experiments import matsuoka_runs

    cfg = _cfg()
    table, traj = matsuoka_runs(cfg, bounces=3, levels={"low": cfg["study"]["stiffness_low"]}, log=True)
    assert len(traj) == 1 and len(table) == 3
    cpg = traj[0]["cpg"]
    for key in ("u1", "u2", "v1", "v2", "zeta", "tonic", "tau", "period"):
        assert np.isfinite(cpg[key]).all(), key
    np.testing.assert_allclose(cpg["zeta"], np.maximum(cpg["u1"], 0) - np.maximum(cpg["u2"], 0))
    path = tmp_path / "m.mcap"
    write_trajectories_mcap(path, traj, cfg)
    topics = read_mcap_summary(path)["message_counts"]
    assert topics[f"/{traj[0]['run_id']}/cpg"] == len(traj[0]["t"])


def test_floquet_against_monte_carlo_takes_the_nearest_grid_point():
    import pandas as pd

    from bbstudy.studies.floquet import floquet_against_monte_carlo

    summary = pd.DataFrame({"stiffness_level": ["low", "low", "high"], "stiffness": [25.0, 25.0, 1025.0],
                            "ball_mass": [0.05] * 3, "target_height": [0.5, 2.0, 0.5],
                            "found": [True, True, False], "stable": [True, True, False],
                            "spectral_radius": [0.9, 0.95, np.nan]})
    region = pd.DataFrame({"ball_mass": [0.04, 0.04, 0.07, 0.04, 0.04], "stiffness_level": ["low", "low", "low", "high", "high"],
                           "target_height": [0.5, 2.1, 0.5, 0.5, 2.1], "successes": [3, 0, 0, 2, 0],
                           "starts": [3, 3, 3, 3, 3]})
    out = floquet_against_monte_carlo(summary, region)
    assert list(out.mc_ball_mass) == [0.04] * 3
    assert list(out.mc_target_height) == [0.5, 2.1, 0.5]
    # stable orbit and success; stable orbit but no start succeeds; no orbit but success
    assert list(out.mc_success) == [True, False, True]
    assert list(out.agree) == [True, False, False]


# ------------------------------------------------------------------ calibration


def _small_calibration_cfg(**space):
    cfg = _cfg()
    cal = cfg["matsuoka"]["calibration"]
    cal.update(trials=3, startup_trials=2, target_heights=[0.5], starts=2)
    if space:
        cal["search_space"] = space
    return cfg


def test_calibration_is_seeded_and_reports_before_and_after():
    from bbstudy.studies.calibration import calibrate

    space = {"law_gain": {"low": 0.1, "high": 0.4}, "tonic_input": {"low": 0.5, "high": 0.9}}
    cfg = _small_calibration_cfg(**space)
    best, report, trials = calibrate(cfg)
    best2, report2, trials2 = calibrate(cfg)
    assert best == best2  # same config and seed, same search
    import pandas.testing as pd_testing

    drop = ["datetime_start", "datetime_complete", "duration"]
    pd_testing.assert_frame_equal(trials.drop(columns=drop, errors="ignore"), trials2.drop(columns=drop, errors="ignore"))
    pd_testing.assert_frame_equal(report, report2)
    assert len(trials) == 3 and set(best) == set(space)
    for k, b in space.items():
        assert b["low"] <= best[k] <= b["high"]
    # the first trial is the uncalibrated start (the report's "before")
    first = trials.iloc[0]
    assert first["params_law_gain"] == cfg["matsuoka"]["calibration"]["initial"]["law_gain"]
    assert list(report.target_height) == [0.5] and (report.starts == 2).all()
    for col in ("success_rate_before", "success_rate_after"):
        assert report[col].between(0, 1).all()
    # another seed, another search
    cfg["seed"] += 1
    assert calibrate(cfg)[0] != best


def test_a_cpg_that_cannot_oscillate_fails_its_trial_not_the_study():
    from bbstudy.studies.calibration import calibrate
    from bbstudy.model.matsuoka import matsuoka_parameters

    cfg = _cfg()
    with pytest.raises(ValueError, match="does not oscillate"):
        matsuoka_parameters(cfg, tau_ratio=0.2)  # 1 + tau/tau' = 6 > w
    # a search range that reaches outside the oscillation condition (w = 2.5 needs
    # tau'/tau > 2/3): the start, clipped to 0.7, oscillates; searched values below fail
    cfg = _small_calibration_cfg(tau_ratio={"low": 0.2, "high": 0.7})
    best, report, trials = calibrate(cfg)
    failed = trials[trials.state == "FAIL"]
    assert len(failed) >= 1 and (trials.state == "COMPLETE").sum() >= 1
    assert failed.user_attrs_failure_reason.str.contains("does not oscillate").all()
    assert best["tau_ratio"] > 2 / 3
