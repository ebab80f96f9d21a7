"""The exact contact propagator against direct DOP853 integration and closed forms."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from bbstudy.model.ball import rigid_floor_restitution
from bbstudy.model.contact import contact_modes, contact_propagator, contact_propagator_expm, contact_rhs
from bbstudy.model.parameters import ImpactParameters


def _params(rng):
    return ImpactParameters.from_physical(
        ball_mass=rng.uniform(0.01, 0.2),
        ball_radius=rng.uniform(0.01, 0.05),
        quality_factor=rng.uniform(2.0, 20.0),
        racket_mass=rng.uniform(0.5, 2.0),
        arm_stiffness=rng.uniform(10.0, 2000.0),
        arm_damping=rng.uniform(0.5, 20.0),
        contact_time=rng.uniform(0.02, 0.03),
        gravity=9.81,
        rule=rng.choice(["paper", "modal"]),
    )


def _dop853(p, z0, A, w, T, th):
    xu = lambda t: A * np.sin(w * t + th)  # noqa: E731
    vu = lambda t: A * w * np.cos(w * t + th)  # noqa: E731
    au = lambda t: -A * w * w * np.sin(w * t + th)  # noqa: E731
    X0 = np.array([z0[0] + xu(0), z0[1] + xu(0), z0[2] + vu(0), z0[3] + vu(0)])
    sol = solve_ivp(
        lambda t, X: contact_rhs(p, X, xu(t), vu(t), au(t)), (0, T), X0, method="DOP853", rtol=1e-13, atol=1e-15
    )
    X = sol.y[:, -1]
    return np.array([X[0] - xu(T), X[1] - xu(T), X[2] - vu(T), X[3] - vu(T)])


def test_propagators_agree_with_dop853_over_a_spread_of_parameters():
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(40):
        p = _params(rng)
        A, w = rng.uniform(0.01, 0.2), rng.uniform(5.0, 20.0)
        th = rng.uniform(0, 2 * np.pi)
        z0 = np.array([p.ball_radius, rng.uniform(-0.01, 0.01), -rng.uniform(0.5, 8.0), rng.uniform(-1, 1)])
        ref = _dop853(p, z0, A, w, p.contact_time, th)
        modal = contact_propagator(contact_modes(p), z0, A, w, p.contact_time, th)
        expm = contact_propagator_expm(p, z0, A, w, p.contact_time, th)
        scale = np.abs(ref).max()
        worst = max(worst, np.abs(modal - ref).max() / scale, np.abs(expm - ref).max() / scale)
    assert worst < 1e-8


def test_batched_propagator_matches_row_by_row():
    rng = np.random.default_rng(3)
    p = _params(rng)
    n = 50
    z0 = np.column_stack([np.full(n, p.ball_radius), np.zeros(n), -rng.uniform(1, 5, n), np.zeros(n)])
    A, w = rng.uniform(0.02, 0.1, n), rng.uniform(8, 12, n)
    batch = contact_propagator(contact_modes(p), z0, A, w, p.contact_time)
    rows = np.array([contact_propagator_expm(p, z0[i], A[i], w[i], p.contact_time) for i in range(n)])
    np.testing.assert_allclose(batch, rows, rtol=1e-10, atol=1e-13)


def test_rigid_racket_limit_gives_the_floor_restitution():
    # A racket that cannot move (huge mass and stiffness), no gravity: the ball's spring
    # returns to rest length after half a damped period with e = exp(-zeta pi / sqrt(1-zeta^2)).
    Q, m_b, k_b = 5.48, 0.05, 800.0
    p = ImpactParameters(
        ball_mass=m_b,
        ball_radius=0.02,
        ball_stiffness=k_b,
        ball_damping=np.sqrt(k_b * m_b) / Q,
        racket_mass=1e12,
        arm_stiffness=1e14,
        arm_damping=0.0,
        contact_time=0.0,
        gravity=0.0,
    )
    zeta = 1 / (2 * Q)
    half_period = np.pi / (np.sqrt(k_b / m_b) * np.sqrt(1 - zeta**2))
    z = contact_propagator(contact_modes(p), np.array([0.02, 0.0, -3.0, 0.0]), 0.0, 1.0, half_period)
    assert z[0] == pytest.approx(0.02, abs=1e-9)  # back at its radius
    assert z[2] / 3.0 == pytest.approx(rigid_floor_restitution(Q), rel=1e-8)


def test_no_ball_means_the_racket_tracks_its_reference():
    # With k_b = c_b = 0 the impedance law keeps e = 0: the racket follows x_u exactly.
    p = ImpactParameters(
        ball_mass=0.05,
        ball_radius=0.02,
        ball_stiffness=0.0,
        ball_damping=0.0,
        racket_mass=1.0,
        arm_stiffness=25.0,
        arm_damping=5.0,
        contact_time=0.025,
        gravity=9.81,
    )
    z = contact_propagator_expm(p, np.array([0.5, 0.0, 1.0, 0.0]), 0.05, 10.0, 0.3)
    assert abs(z[1]) < 1e-15 and abs(z[3]) < 1e-15
