"""The actuator limit of the simplified model (MODEL 9 item 4, ``actuator.limit``): the cap
in every engine (numpy map, compiled map, continuous simulator, symbolic map and
Jacobian, fixed points), the cap a height needs, and its config errors."""

from __future__ import annotations

import numpy as np
import pytest

from bbstudy.analysis.fixed_point import solve_fixed_points
from bbstudy.claims.readings import out_of_scope
from bbstudy.config import ConfigError, load_config
from bbstudy.engines.map import reduced_map, simulate_map, start_state
from bbstudy.engines.ode import simulate_continuous
from bbstudy.model import readings
from bbstudy.model import status as st
from bbstudy.model.control import saturated
from bbstudy.model.parameters import ControlParameters, control_parameters, impact_parameters
from bbstudy.model.racket import SinusoidRacket
from bbstudy.stages.common import resolved
from bbstudy.studies.actuator import needed_cap

LIMITS = ("amplitude", "velocity")
K_LOW = 25.0


@pytest.fixture(scope="module")
def caps():
    """What K_low needs at the default ball and gain for h_p = 2 m, per limit."""
    cfg = load_config()
    return {limit: needed_cap(cfg, limit, 2.0) for limit in LIMITS}


def capped(limit, cap, *more):
    return load_config(overrides=[f"actuator.limit={limit}", f"actuator.max={cap!r}", *more])


def peak(run_or_amplitude, omega):
    return run_or_amplitude * omega


# ----------------------------------------------------------------- the law and caps


def test_actuator_caps_by_limit():
    assert readings.actuator_caps("none") == (np.inf, np.inf)
    assert readings.actuator_caps("amplitude", 0.2) == (0.2, np.inf)
    assert readings.actuator_caps("velocity", 1.5) == (np.inf, 1.5)
    with pytest.raises(ValueError, match=r"'torque' is not one of \('none', 'amplitude', 'velocity'\)"):
        readings.actuator_caps("torque", 1.0)
    for bad in (None, 0.0, -1.0, True, {"needed_at_height": 2.0}):
        with pytest.raises(ValueError, match=r"needs actuator\.max, a number > 0"):
            readings.actuator_caps("velocity", bad)


def test_without_a_cap_the_law_keeps_its_bits():
    x = np.array([0.05, np.nan, 1e300, -0.1])
    out = saturated(x, np.array([3.0, 3.0, np.nan, 0.0]), ControlParameters(gain=0.1, target_height=0.5))
    np.testing.assert_array_equal(out, x)
    assert ControlParameters(gain=0.1, target_height=0.5).limit == "none"


def test_the_cap_clips_and_keeps_nan():
    c = ControlParameters(gain=0.1, target_height=0.5, velocity_cap=1.0)
    out = saturated(np.array([0.5, 0.1, np.nan]), np.array([4.0, 4.0, 4.0]), c)
    np.testing.assert_array_equal(out, [0.25, 0.1, np.nan])
    assert c.limit == "velocity"
    with pytest.raises(ValueError, match="not both"):
        _ = ControlParameters(gain=0.1, target_height=0.5, amplitude_cap=1.0, velocity_cap=1.0).limit


# ---------------------------------------------------------------- in every engine


def _runs(cfg, height, n=200, bounces=60):
    rng = np.random.default_rng(3)
    p = impact_parameters(cfg, arm_stiffness=K_LOW)
    c = control_parameters(cfg, target_height=height)
    start = start_state(rng.uniform(0.03, 0.3, n), rng.uniform(0.05, 0.5, n), rng.uniform(3.0, 7.0, n), p.ball_radius)
    return simulate_map(*start, bounces, p, c), start, p, c


@pytest.mark.parametrize("limit", LIMITS)
def test_a_saturated_actuator_never_exceeds_its_cap(caps, limit):
    """The map at h_p = 3 m with the cap of 2 m: every command after the first keeps the
    cap, and the cap binds; without it the same runs go above it (the check can fail)."""
    cap = caps[limit]
    run, *_ = _runs(capped(limit, cap), 3.0)
    free, *_ = _runs(load_config(), 3.0)
    ok = run.status[:, -1] == st.OK
    assert ok.sum() >= 50

    def used(r):  # the command A_{k+1} and what the cap bounds: A or A omega_k
        return r.amplitude[:, 1:] if limit == "amplitude" else r.amplitude[:, 1:] * r.omega[:, :-1]

    assert np.nanmax(used(run)) <= cap * (1 + 1e-12)
    assert np.allclose(used(run)[ok, -1], cap, rtol=1e-9)  # settled on the cap
    assert np.nanmax(used(free)) > cap * 1.2


@pytest.mark.parametrize("limit", LIMITS)
def test_the_continuous_simulator_keeps_the_cap(caps, limit):
    cap = caps[limit]
    cfg = capped(limit, cap)
    p, c = impact_parameters(cfg, arm_stiffness=K_LOW), control_parameters(cfg, target_height=3.0)
    A, xb, vb, xr = start_state([0.25], [0.2], [6.0], p.ball_radius)
    cont = simulate_continuous(
        p, SinusoidRacket(float(A[0]), c, p.gravity, p.ball_radius), (xb[0], vb[0]), (xr[0], np.nan), 40
    )
    assert all(b["status"] == st.OK for b in cont.bounces)
    amplitude = np.array([b["amplitude"] for b in cont.bounces])
    omega = np.array([b["omega"] for b in cont.bounces])
    used = amplitude[1:] if limit == "amplitude" else amplitude[1:] * omega[:-1]
    assert used.max() <= cap * (1 + 1e-12)
    assert used[-1] == pytest.approx(cap, rel=1e-6)


@pytest.mark.parametrize("limit", LIMITS)
def test_map_and_fixed_contact_simulator_agree_under_each_limit(caps, limit, map_matches_fixed_contact_simulator):
    """MODEL 9's check for every option, here with the cap binding (h_p = 3 m, cap of 2 m)."""
    cfg = capped(limit, caps[limit])
    p, c = impact_parameters(cfg, arm_stiffness=K_LOW), control_parameters(cfg, target_height=3.0)
    map_matches_fixed_contact_simulator(p, c, (0.25, 0.2, 6.0))


@pytest.mark.numba
@pytest.mark.parametrize("limit", LIMITS)
def test_the_compiled_map_caps_alike(caps, limit):
    from bbstudy.engines.fast import simulate_map_compiled

    run, start, p, c = _runs(capped(limit, caps[limit]), 3.0, n=500)
    new = simulate_map_compiled(*start, 60, p, c)
    np.testing.assert_array_equal(new.status, run.status)
    for name in ("amplitude", "omega", "apex", "x_b", "v_b"):
        np.testing.assert_allclose(getattr(new, name), getattr(run, name), rtol=1e-12, atol=0.0, err_msg=name)


@pytest.mark.parametrize("limit", LIMITS)
def test_symbolic_map_and_jacobian_under_each_limit(symbolic_map, caps, limit, central_differences):
    """The generated variant against the numpy map (values) and central differences
    (derivatives), on states where the cap binds and where it does not."""
    cfg = capped(limit, caps[limit])
    rng = np.random.default_rng(11)
    n = 300
    p = impact_parameters(cfg, arm_stiffness=rng.uniform(25.0, 1025.0, n), ball_mass=rng.uniform(0.01, 0.3, n))
    c = control_parameters(cfg, gain=rng.uniform(0.0, 0.3, n), target_height=rng.uniform(0.5, 4.0, n))
    X = np.column_stack(
        [rng.uniform(0.05, 0.3, n), rng.uniform(0.05, 0.5, n), rng.uniform(0.4, 1.2, n), rng.uniform(2.5, 7.0, n)]
    )
    ref, code = reduced_map(X, p, c)
    sym = symbolic_map.map(X, p, c)
    ok = code == st.OK
    assert ok.sum() >= 100
    np.testing.assert_allclose(sym[ok], ref[ok], rtol=1e-10, atol=1e-12)
    # the rows clearly on one side of the kink: the derivative is defined there
    free = control_parameters(load_config(), gain=c.gain, target_height=c.target_height)
    law = reduced_map(X, p, free)[0][:, 0]
    bound = caps[limit] if limit == "amplitude" else caps[limit] * X[:, 2] / (2 * np.pi - X[:, 1])
    side = ok & (np.abs(law - bound) > 1e-3 * bound)
    binding = side & (law > bound)
    assert binding.sum() >= 20 and (side & ~binding).sum() >= 20
    J = symbolic_map.jacobian(X, p, c)
    J_fd = central_differences(X, p, c)
    good = side & np.isfinite(J_fd).all(axis=(1, 2)) & np.isfinite(J).all(axis=(1, 2))
    err = np.linalg.norm(J[good] - J_fd[good], axis=(1, 2)) / np.linalg.norm(J_fd[good], axis=(1, 2))
    assert err.max() <= 1e-6
    if limit == "amplitude":  # on the cap, A' does not move with the state
        np.testing.assert_array_equal(J[good & binding][:, 0, :], 0.0)


@pytest.mark.parametrize("limit", LIMITS)
def test_fixed_points_under_a_cap(caps, limit):
    """Below the cap's height the free law's fixed point, to the bit; above it the one on
    the cap, which holds the ball at the height the cap was computed for (2 m)."""
    cap = caps[limit]
    cfg, free_cfg = capped(limit, cap), load_config()
    heights = np.array([0.5, 1.0, 1.9, 2.5, 3.0, 4.0])
    p = impact_parameters(cfg, arm_stiffness=np.full(heights.shape, K_LOW))
    fp = solve_fixed_points(p, control_parameters(cfg, target_height=heights))
    free = solve_fixed_points(p, control_parameters(free_cfg, target_height=heights))
    assert fp.converged.all() and free.converged.all()
    below = heights < 2.0
    np.testing.assert_array_equal(fp.state[below], free.state[below])
    A, phi, dt, V = fp.state[~below].T
    used = A if limit == "amplitude" else A * (2 * np.pi - phi) / dt
    np.testing.assert_allclose(used, cap, rtol=1e-12)
    apex = A * np.sin(phi) + cfg["ball"]["radius"] + V * V / (2 * cfg["gravity"])
    np.testing.assert_allclose(apex, 2.0, rtol=1e-9)
    # a fixed point of the capped map, not of the free one
    c = control_parameters(cfg, target_height=heights[~below])
    sub = impact_parameters(cfg, arm_stiffness=np.full(int((~below).sum()), K_LOW))
    nxt, code = reduced_map(fp.state[~below], sub, c)
    assert np.all(code == st.OK) and np.abs(nxt - fp.state[~below]).max() <= 1e-12


# ------------------------------------------------------------------- the config


def test_a_cap_named_by_its_height_is_computed(caps):
    cfg = load_config(overrides=["actuator.limit=velocity", 'actuator.max={"needed_at_height": 2.0}'])
    assert cfg["actuator"]["max"] == {"needed_at_height": 2.0}
    assert resolved(cfg, None)["actuator"]["max"] == caps["velocity"]
    with pytest.raises(ValueError, match=r"needs actuator\.max, a number > 0, not \{.needed_at_height.: 2\.0\}"):
        control_parameters(cfg)  # never with the height in place of the number


def test_a_limit_needs_its_cap():
    with pytest.raises(ConfigError) as info:
        load_config(overrides=["actuator.limit=amplitude"])
    assert info.value.key == "actuator.max"
    assert "must be a number > 0 or {needed_at_height: h} with actuator.limit = amplitude" in info.value.allowed


def test_a_height_without_a_fixed_point_has_no_cap():
    cfg = load_config(overrides=["actuator.limit=amplitude", 'actuator.max={"needed_at_height": 0.01}'])
    with pytest.raises(ConfigError) as info:
        resolved(cfg, None)
    assert info.value.key == "actuator.max"
    assert "K_low has no fixed point at h_p = 0.01 m" in info.value.allowed


def test_the_matsuoka_claims_are_not_a_test_of_a_simplified_model_option():
    barred = out_of_scope({"actuator.limit": "velocity", "actuator.max": 1.2}, ())
    assert list(barred) == ["matsuoka_highest"]
    assert "actuator.limit = velocity does not reach the matsuoka model" in barred["matsuoka_highest"]
    assert list(out_of_scope({"racket.flight": "persist"}, ())) == ["matsuoka_highest"]
    assert out_of_scope({"arm.damping_rule": "proportional"}, ()) == {}  # both models' arm (MODEL 9 item 2)
    assert out_of_scope({"ball.quality_factor": 2.0}, ("matsuoka_highest",)) == {}
    assert out_of_scope({"perturbation.factor": 0.75}, ()) == {}  # no model option: the tables stand
    # with another override that reaches the loop, its recomputed table tests the reading
    assert out_of_scope({"actuator.limit": "amplitude", "ball.quality_factor": 2.0}, ("matsuoka_highest",)) == {}
