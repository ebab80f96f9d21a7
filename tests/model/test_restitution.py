"""The instantaneous-restitution baseline against the closed forms of MODEL.md 6."""

import numpy as np
import pytest

from bbstudy.model.parameters import ControlParameters
from bbstudy.model.restitution import (
    closed_loop_fixed_point,
    closed_loop_jacobian,
    closed_loop_map,
    open_loop_map,
    period_one_jacobian,
    period_one_orbit,
    period_one_stability_bounds,
)

G, ALPHA = 9.81, 0.75
OMEGA = 2 * np.pi / 0.6


def _numeric_orbit(A, branch="stable"):
    """Period-1 orbit found by Newton on the exact map, from a perturbed closed form."""
    orb = period_one_orbit(A, OMEGA, ALPHA, G, branch)
    x = np.array([orb["impact_time"] + 1e-4, orb["velocity"] * (1 + 1e-4)])
    T = 2 * np.pi / OMEGA
    for _ in range(30):
        F = np.array(open_loop_map(*x, A, OMEGA, ALPHA, G)) - x - [T, 0.0]
        J = _fd_jacobian(x, A) - np.eye(2)
        x = x - np.linalg.solve(J, F)
    return x


def _fd_jacobian(x, A, h=1e-6):
    J = np.zeros((2, 2))
    for j in range(2):
        d = np.zeros(2)
        d[j] = h
        J[:, j] = (
            np.array(open_loop_map(*(x + d), A, OMEGA, ALPHA, G))
            - np.array(open_loop_map(*(x - d), A, OMEGA, ALPHA, G))
        ) / (2 * h)
    return J


@pytest.mark.parametrize("A", [0.045, 0.06, 0.1, 0.2])
def test_period_one_orbit_and_jacobian_match_closed_form(A):
    orb = period_one_orbit(A, OMEGA, ALPHA, G)
    x = _numeric_orbit(A)
    assert x[0] == pytest.approx(orb["impact_time"], abs=1e-8)
    assert x[1] == pytest.approx(orb["velocity"], rel=1e-8)
    J_num = _fd_jacobian(x, A)
    J_cf = period_one_jacobian(orb["racket_acceleration"], ALPHA, G)
    assert np.abs(J_num - J_cf).max() / np.abs(J_cf).max() < 1e-8
    assert np.linalg.det(J_cf) == pytest.approx(ALPHA**2, rel=1e-12)


@pytest.mark.slow
def test_stability_switches_where_the_closed_form_says():
    lo, hi = period_one_stability_bounds(ALPHA, G)
    T = 2 * np.pi / OMEGA
    v_r = (1 - ALPHA) / (1 + ALPHA) * G * T / 2
    A_min = v_r / OMEGA  # the orbit exists from here on, with a* = 0
    # |a*| = A omega^2 sin(theta) grows with A: scan A across the lower bound
    verdicts = []
    for A in np.linspace(A_min * 1.001, A_min * 8, 80):
        orb = period_one_orbit(A, OMEGA, ALPHA, G)
        a = orb["racket_acceleration"]
        J = _fd_jacobian(_numeric_orbit(A), A)
        stable_numeric = np.abs(np.linalg.eigvals(J)).max() < 1
        stable_closed = lo < a < hi
        verdicts.append((stable_numeric, stable_closed))
    assert all(n == c for n, c in verdicts)
    assert {c for _, c in verdicts} == {True, False}  # the scan does cross the switch
    # the other branch (racket accelerating at impact, a* > 0) is unstable
    A = 0.1
    J = _fd_jacobian(_numeric_orbit(A, "unstable"), A)
    assert np.abs(np.linalg.eigvals(J)).max() > 1


def test_closed_loop_fixed_point_and_jacobian():
    c = ControlParameters(gain=0.05, target_height=0.5)
    A, V = closed_loop_fixed_point(ALPHA, c, G, 0.02)
    A1, V1, apex = closed_loop_map(A, V, ALPHA, c, G, 0.02)
    assert pytest.approx(A, rel=1e-14) == A1 and pytest.approx(V, rel=1e-14) == V1
    assert apex == pytest.approx(0.5, rel=1e-14)
    h = 1e-7
    J = np.column_stack(
        [
            (
                np.array(closed_loop_map(A + h, V, ALPHA, c, G, 0.02)[:2])
                - np.array(closed_loop_map(A - h, V, ALPHA, c, G, 0.02)[:2])
            )
            / (2 * h),
            (
                np.array(closed_loop_map(A, V + h, ALPHA, c, G, 0.02)[:2])
                - np.array(closed_loop_map(A, V - h, ALPHA, c, G, 0.02)[:2])
            )
            / (2 * h),
        ]
    )
    np.testing.assert_allclose(J, closed_loop_jacobian(A, V, ALPHA, c, G), rtol=1e-6, atol=1e-9)
