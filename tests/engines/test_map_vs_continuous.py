"""The discretized map against the continuous DOP853 simulator (paper Fig. 3, MODEL.md 4-5)."""

import numpy as np
import pytest

from bbstudy.engines.map import reduced_map, simulate_map, start_state
from bbstudy.engines.ode import simulate_continuous
from bbstudy.model import status as st
from bbstudy.model.parameters import ControlParameters, control_parameters, impact_parameters
from bbstudy.model.racket import SinusoidRacket

COLUMNS = ["amplitude", "phase", "omega", "apex", "x_b", "x_r", "v_b"]


def _both(p, c, start, K, contact_end):
    A, xb, vb, xr = start_state(*start, p.ball_radius)
    run = simulate_map(A, xb, vb, xr, K, p, c)
    gen = SinusoidRacket(float(A[0]), c, p.gravity, p.ball_radius)
    cont = simulate_continuous(p, gen, (xb[0], vb[0]), (xr[0], np.nan), K, contact_end=contact_end)
    return run, cont


@pytest.mark.parametrize(
    ("k_r", "gain", "start"),
    [
        (25.0, 0.05, ([0.03], [0.2], [2.6])),
        (1025.0, 0.1, ([0.07], [0.4], [3.4])),
        (25.0, 0.02, ([0.05], [0.1], [3.0])),
    ],
)
def test_map_and_fixed_contact_simulator_agree_over_50_bounces(default_config, k_r, gain, start):
    p = impact_parameters(default_config, arm_stiffness=k_r)
    c = control_parameters(default_config, gain=gain)
    run, cont = _both(p, c, start, 50, "fixed")
    assert len(cont.bounces) == 50 and all(b["status"] == st.OK for b in cont.bounces)
    assert np.all(run.status == st.OK)
    for name in COLUMNS:
        ode = np.array([b[name] for b in cont.bounces])
        scale = max(1.0, np.abs(run.__getattribute__(name)[0]).max())
        assert np.abs(ode - getattr(run, name)[0]).max() / scale < 1e-7, name


def test_separation_contact_differs_from_the_map_but_converges_to_target(default_config):
    p = impact_parameters(default_config)
    c = control_parameters(default_config)
    _run, cont = _both(p, c, ([0.03], [0.2], [2.6]), 60, "separation")
    durations = np.array([b["contact_duration"] for b in cont.bounces[:-1]])
    assert np.all(np.abs(durations - p.contact_time) > 1e-6)  # a real, different contact end
    apex = np.array([b["apex"] for b in cont.bounces])
    assert np.abs(apex[-10:] - c.target_height).max() < 0.02


def test_reduced_map_matches_full_map_when_ball_leaves_at_its_radius(default_config):
    # In reduced coordinates the ball leaves at x_b = x_r + r; feeding the reduced map
    # the full map's (A, phi, dt, v_b) gives the full map's next A and v_b exactly.
    p = impact_parameters(default_config)
    c = control_parameters(default_config)
    A, xb, vb, xr = start_state([0.04, 0.06], [0.15, 0.3], [2.9, 3.2], p.ball_radius)
    run = simulate_map(A, xb, vb, xr, 2, p, c)
    state = np.column_stack([run.amplitude[:, 0], run.phase[:, 0], run.flight[:, 0], run.v_b[:, 0]])
    nxt, code = reduced_map(state, p, c)
    assert np.all(code == st.OK)
    np.testing.assert_allclose(nxt[:, 0], run.amplitude[:, 1], rtol=1e-14)
    np.testing.assert_allclose(nxt[:, 3], run.v_b[:, 1], rtol=1e-14)


def test_bad_rows_are_flagged_and_do_not_stop_the_batch(default_config):
    p = impact_parameters(default_config)
    c = control_parameters(default_config)
    # row 0 fine; row 1: racket above its amplitude (phase); row 2: ball falling (not rising)
    A = np.array([0.05, 0.01, 0.05])
    xr = np.array([0.01, 0.02, 0.01])
    xb = xr + p.ball_radius
    vb = np.array([3.0, 3.0, -1.0])
    run = simulate_map(A, xb, vb, xr, 5, p, c)
    assert list(run.final_status) == [st.OK, st.PHASE, st.NOT_RISING]
    assert np.isfinite(run.amplitude[0]).all() and np.isnan(run.amplitude[1, 1:]).all()
    state = np.array([[0.05, 0.2, 0.6, 3.0], [0.05, 0.2, 0.6, np.nan], [0.05, 0.2, -0.6, 3.0]])
    nxt, code = reduced_map(state, p, c)
    assert code[0] == st.OK and code[1] == st.DIVERGED and code[2] == st.FLIGHT
    assert np.isnan(nxt[1:]).all()


def test_continuous_run_records_its_failure(default_config):
    p = impact_parameters(default_config)
    c = ControlParameters(gain=0.05, target_height=0.5)
    gen = SinusoidRacket(0.01, c, p.gravity, p.ball_radius)
    cont = simulate_continuous(p, gen, (0.02 + p.ball_radius, 3.0), (0.02, 0.0), 10)
    assert cont.bounces[-1]["status"] == st.PHASE and len(cont.bounces) == 1


def test_scalar_and_batched_parameters_agree(default_config):
    masses = np.array([0.02, 0.05, 0.1])
    p_batch = impact_parameters(default_config, ball_mass=masses)
    c = control_parameters(default_config)
    A, xb, vb, xr = start_state(np.full(3, 0.05), np.full(3, 0.2), np.full(3, 3.0), 0.02)
    batch = simulate_map(A, xb, vb, xr, 20, p_batch, c)
    for i, m in enumerate(masses):
        single = simulate_map(
            A[i : i + 1],
            xb[i : i + 1],
            vb[i : i + 1],
            xr[i : i + 1],
            20,
            impact_parameters(default_config, ball_mass=m),
            c,
        )
        np.testing.assert_allclose(batch.apex[i], single.apex[0], rtol=1e-13)
