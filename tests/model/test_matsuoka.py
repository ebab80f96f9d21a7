"""The Matsuoka closed loop's model (MODEL.md 8): the CPG and the arm decomposition."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from bbstudy.config import load_config
from bbstudy.engines.ode import simulate_matsuoka
from bbstudy.model.matsuoka import cpg_constants, cpg_rhs, measure_cpg, oscillates, params_from_config


def _cfg():
    return load_config()


# --------------------------------------------------------------------------- CPG


@pytest.mark.slow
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


def test_a_cpg_that_cannot_oscillate_is_refused():
    from bbstudy.model.matsuoka import matsuoka_parameters

    with pytest.raises(ValueError, match="does not oscillate"):
        matsuoka_parameters(_cfg(), tau_ratio=0.2)  # 1 + tau/tau' = 6 > w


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
        sol = solve_ivp(
            rhs, (t, t_end), y, method="DOP853", rtol=1e-12, atol=1e-12, events=ev, dense_output=True, args=(contact,)
        )
        pieces.append((t, sol.t[-1], sol.sol))
        if sol.status == 1:
            t, y, contact = float(sol.t_events[0][0]), sol.y_events[0][0].copy(), not contact
        else:
            break
    return pieces


@pytest.mark.slow
def test_racket_is_reference_plus_deviation_against_undecomposed_arm():
    cfg = _cfg()
    mp, impact = params_from_config(
        cfg, arm_stiffness=cfg["study"]["stiffness_high"], law_gain=0.0, period_law="fixed", coupling_gain=0.3
    )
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


# ------------------------------------------- the arm's options (MODEL 9 items 2 and 3)


@pytest.mark.parametrize("schedule", ["contact", "always"])
@pytest.mark.parametrize("level", ["stiffness_low", "stiffness_high"])
def test_the_default_row_has_one_arm_damping_and_the_impedance_law(level, schedule):
    """Under ``fixed`` and ``impedance`` (the defaults) the filter's, the flight's and the
    contact's dampers are ``arm.damping`` itself, and the law's coefficients the impedance's."""
    from bbstudy.engines.fast import PARAM_NAMES, param_row

    cfg = load_config(overrides=[f"matsuoka.arm.stiffness_schedule={schedule}"])
    assert (cfg["arm"]["damping_rule"], cfg["arm"]["law"]) == ("fixed", "impedance")
    mp, impact = params_from_config(cfg, arm_stiffness=cfg["study"][level])
    row = dict(zip(PARAM_NAMES, param_row(mp, impact), strict=True))
    assert row["c_r"] == row["c_r_flight"] == row["c_r_contact"] == cfg["arm"]["damping"]
    assert mp.filter_damping == impact.arm_damping == cfg["arm"]["damping"]
    law = [row[f"arm_{name}"] for name in ("feedforward", "reference", "spring", "damper")]
    assert law == [1.0, 1.0, 1.0, 1.0]


@pytest.mark.parametrize(
    ("overrides", "dampers"),
    [
        ([], (5.0, 5.0, 5.0)),
        (["arm.damping_rule=proportional"], (10.0, 10.0, 205.0)),  # c_r0 k / K_low at 50 and 1025 N/m
        (["arm.damping_rule=proportional", "matsuoka.arm.stiffness_schedule=always"], (10.0, 205.0, 205.0)),
        (["arm.damping_rule=damping_ratio"], (np.sqrt(50.0), np.sqrt(50.0), np.sqrt(1025.0))),  # 2 zeta sqrt(k m_r)
    ],
)
def test_the_damping_rule_is_applied_at_each_stiffness_of_the_arm(overrides, dampers):
    """The rule (MODEL 9 item 2) at the stiffness of each place the arm's damping enters:
    the reference filter at K_filter, the deviation in flight at its stiffness (K_filter
    under the schedule ``contact``, k_r under ``always``), the contact at k_r; the
    generator's equations and the parameter row use them, the law in contact is
    ``arm.law`` (item 3)."""
    from bbstudy.engines.fast import PARAM_NAMES, param_row
    from bbstudy.model.matsuoka import generator_rhs

    cfg = load_config(overrides=[*overrides, "matsuoka.arm.filter_stiffness=50.0", "arm.law=anchored"])
    mp, impact = params_from_config(cfg, arm_stiffness=1025.0)
    row = dict(zip(PARAM_NAMES, param_row(mp, impact), strict=True))
    np.testing.assert_allclose([row["c_r"], row["c_r_flight"], row["c_r_contact"]], dampers, rtol=1e-15)
    law = [row[f"arm_{name}"] for name in ("feedforward", "reference", "spring", "damper")]
    assert impact.arm_law == "anchored" and law == [0.0, 0.0, 1.0, 1.0]
    # generator_rhs: x_u'' by the filter's damper, e'' by the flight's (x_u = e = 0, zeta = 0)
    s = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0])
    ds = generator_rhs(s, 1.0, 0.1, 0.0, mp, impact)[0]
    np.testing.assert_allclose(-ds[[5, 7]] * impact.racket_mass, dampers[:2], rtol=1e-15)
