"""Ball stiffness rules and damping against the limits and closed forms of MODEL.md 2."""

import numpy as np
import pytest

from bbstudy.model.ball import (
    ball_damping,
    ball_stiffness,
    contact_frequency,
    modal_forbidden_window,
    rigid_floor_restitution,
)

M_B, M_R, T_C = 0.05, 1.0, 0.025


@pytest.mark.parametrize("rule", ["paper", "modal"])
def test_rigid_arm_limit(rule):
    w2 = contact_frequency(T_C) ** 2
    k = ball_stiffness(M_B, 1e14, M_R, T_C, rule)
    assert k == pytest.approx(w2 * M_B, rel=1e-9)


@pytest.mark.parametrize("rule", ["paper", "modal"])
def test_free_racket_limit(rule):
    w2 = contact_frequency(T_C) ** 2
    k = ball_stiffness(M_B, 0.0, M_R, T_C, rule)
    assert k == pytest.approx(w2 * M_B * M_R / (M_B + M_R), rel=1e-12)


@pytest.mark.parametrize("k_r", [0.0, 25.0, 1025.0, 5000.0, 2.0e4, 1.0e6])
@pytest.mark.parametrize("m_b", [0.01, 0.05, 0.2])
def test_modal_rule_puts_contact_frequency_on_a_natural_frequency(k_r, m_b):
    w = float(contact_frequency(T_C))
    k_b = float(ball_stiffness(m_b, k_r, M_R, T_C, "modal"))
    assert k_b > 0
    K = np.array([[k_b, -k_b], [-k_b, k_b + k_r]])
    M = np.diag([m_b, M_R])
    freqs = np.sqrt(np.abs(np.linalg.eigvals(np.linalg.solve(M, K)).real))  # k_r = 0 has a zero mode
    assert np.min(np.abs(freqs - w)) / w < 1e-12


def test_paper_rule_is_not_modal():
    # eq. (3) as printed does not put omega_c on a natural frequency: the two rules differ
    paper, modal = (ball_stiffness(M_B, 1025.0, M_R, T_C, rule) for rule in ("paper", "modal"))
    assert abs(paper - modal) / modal > 1e-3


def test_modal_forbidden_window_is_where_the_rule_fails():
    lo, hi = modal_forbidden_window(M_B, M_R, T_C)
    inside = np.linspace(lo, hi, 7)[1:-1]
    assert np.all(ball_stiffness(M_B, inside, M_R, T_C, "modal") < 0)
    outside = np.array([lo * 0.99, hi * 1.01])
    assert np.all(ball_stiffness(M_B, outside, M_R, T_C, "modal") > 0)


def test_damping_from_quality_factor():
    k_b = 750.0
    c_b = ball_damping(k_b, M_B, 5.48)
    assert np.sqrt(k_b * M_B) / c_b == pytest.approx(5.48, rel=1e-15)
    # the default Q is the tennis-ball restitution of MODEL.md 1
    assert rigid_floor_restitution(5.48) == pytest.approx(0.75, abs=5e-4)


def test_unknown_rule_raises():
    with pytest.raises(ValueError, match="rule"):
        ball_stiffness(M_B, 25.0, M_R, T_C, "other")
