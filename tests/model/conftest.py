"""Shared checks of the model's options (MODEL 9)."""

from __future__ import annotations

import numpy as np
import pytest

from bbstudy.engines.map import reduced_map, simulate_map, start_state
from bbstudy.engines.ode import simulate_continuous
from bbstudy.model import status as st
from bbstudy.model.racket import SinusoidRacket


def _map_matches_fixed_contact_simulator(p, c, start, bounces=50, tolerance=1e-7):
    """MODEL 9's check for every option: the map against the continuous simulator with a
    fixed contact from ``start`` = ``(A, phi, v_b)``, ``bounces`` bounces, every row OK,
    amplitude, phase, apex and ball velocity within ``tolerance`` (relative to max(1, |x|))."""
    A, xb, vb, xr = start_state([start[0]], [start[1]], [start[2]], p.ball_radius)
    run = simulate_map(A, xb, vb, xr, bounces, p, c)
    racket = SinusoidRacket(float(A[0]), c, p.gravity, p.ball_radius)
    cont = simulate_continuous(p, racket, (xb[0], vb[0]), (xr[0], np.nan), bounces, contact_end="fixed")
    assert np.all(run.status == st.OK) and all(b["status"] == st.OK for b in cont.bounces)
    for name in ("amplitude", "phase", "apex", "v_b"):
        ode = np.array([b[name] for b in cont.bounces])
        scale = max(1.0, np.abs(getattr(run, name)[0]).max())
        assert np.abs(ode - getattr(run, name)[0]).max() / scale < tolerance, name


@pytest.fixture
def map_matches_fixed_contact_simulator():
    return _map_matches_fixed_contact_simulator


def _central_differences(X, p, c, step=1e-6):
    """The reduced map's Jacobian at the states ``X`` by central differences (relative step)."""
    J = np.empty((*X.shape, 4))
    for j in range(4):
        h = step * np.abs(X[:, j])
        plus, minus = X.copy(), X.copy()
        plus[:, j] += h
        minus[:, j] -= h
        J[:, :, j] = (reduced_map(plus, p, c)[0] - reduced_map(minus, p, c)[0]) / (2 * h[:, None])
    return J


@pytest.fixture
def central_differences():
    return _central_differences
