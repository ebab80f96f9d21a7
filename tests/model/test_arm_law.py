"""The arm's law in contact (MODEL 9 item 3, ``arm.law``: impedance, anchored, printed) in
every engine of the simplified model: the contact's closed form against the augmented
matrix exponential and against the absolute equations integrated by DOP853, the map
against the fixed-contact simulator, the compiled map, the symbolic map and Jacobian
against central differences, fixed points; the Matsuoka loop and its stages keep the
impedance law; config errors."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from bbstudy.analysis.fixed_point import solve_fixed_points
from bbstudy.config import ConfigError, load_config
from bbstudy.config.calibration import calibration_current
from bbstudy.config.stages import stage_slice
from bbstudy.engines.map import reduced_map, simulate_map, start_state
from bbstudy.model import readings
from bbstudy.model import status as st
from bbstudy.model.contact import (
    ARM_LAWS,
    ArmLaw,
    arm_law,
    contact_modes,
    contact_propagator,
    contact_propagator_expm,
    contact_rhs,
    racket_forcing,
)
from bbstudy.model.matsuoka import matsuoka_impact
from bbstudy.model.parameters import control_parameters, impact_parameters

LAWS = ("anchored", "printed")


def law_config(law, *more):
    return load_config(overrides=[f"arm.law={law}", *more])


def _batch(law, n=40, seed=5):
    rng = np.random.default_rng(seed)
    cfg = law_config(law)
    p = impact_parameters(cfg, arm_stiffness=rng.uniform(25.0, 1025.0, n), ball_mass=rng.uniform(0.01, 0.3, n))
    z0 = np.column_stack([np.full(n, p.ball_radius), np.zeros(n), rng.uniform(-6.0, -1.0, n), np.zeros(n)])
    A, w, phase = rng.uniform(0.02, 0.3, n), rng.uniform(4.0, 12.0, n), rng.uniform(0.0, 2 * np.pi, n)
    return p, z0, A, w, phase


# ----------------------------------------------------------------------- the law


def test_the_laws_are_the_registry_s():
    assert tuple(readings.OPTIONS["arm.law"]) == ARM_LAWS
    assert ARM_LAWS[0] == "impedance" == load_config()["arm"]["law"]


#: each arm law as MODEL 9 item 3 writes it, the racket's acceleration in absolute
#: coordinates: ``(k_r, c_r, m_r, x_r, v_r, x_u, v_u, a_u, F) -> a_r``. A law added to the
#: registry needs its entry here (the next test), and every test below then reaches it.
WRITTEN_LAWS = {
    "impedance": lambda k, c, m, x_r, v_r, x_u, v_u, a_u, F: a_u + (k * (x_u - x_r) + c * (v_u - v_r) + F) / m,
    "anchored": lambda k, c, m, x_r, v_r, x_u, v_u, a_u, F: (-k * x_r + c * (v_u - v_r) + F) / m,
    "printed": lambda k, c, m, x_r, v_r, x_u, v_u, a_u, F: (k * x_r + c * (v_r - v_u) + F) / m,
}


def test_every_law_of_the_registry_is_written_here():
    assert set(ARM_LAWS) == set(WRITTEN_LAWS)


@pytest.mark.parametrize("law", ARM_LAWS)
def test_the_law_s_coefficients_are_its_written_equation(law):
    """contact_rhs (the coefficients of bbstudy.model.contact.arm_law) against the law as
    written, at random states: every engine reads the law through the same coefficients."""
    rng = np.random.default_rng(3)
    p = impact_parameters(law_config(law), arm_stiffness=rng.uniform(25.0, 1025.0, 50))
    X = rng.normal(size=(4, 50))
    x_u, v_u, a_u = rng.normal(size=(3, 50))
    F = p.ball_stiffness * (X[0] - X[1] - p.ball_radius) + p.ball_damping * (X[2] - X[3])
    written = WRITTEN_LAWS[law](p.arm_stiffness, p.arm_damping, p.racket_mass, X[1], X[3], x_u, v_u, a_u, F)
    np.testing.assert_allclose(contact_rhs(p, X, x_u, v_u, a_u)[3], written, rtol=1e-13, atol=1e-12)


def test_racket_forcing():
    p = impact_parameters(load_config(), arm_stiffness=100.0)
    assert arm_law("impedance") == ArmLaw(feedforward=1.0, reference=1.0, spring=1.0, damper=1.0)
    inertia, spring, forced = racket_forcing(p)
    assert (inertia, float(spring), forced) == (0.0, 0.0, False)
    # the impedance law adds no term anywhere: its modes carry none (the default's bits)
    modes = contact_modes(p)
    assert modes.racket_weights is None and modes.racket_spring is None
    inertia, spring, forced = racket_forcing(impact_parameters(law_config("anchored"), arm_stiffness=100.0))
    assert inertia == 1.0 and forced and spring == pytest.approx(-100.0)  # k_r / m_r with m_r = 1 kg
    inertia, spring, forced = racket_forcing(impact_parameters(law_config("printed"), arm_stiffness=100.0))
    assert inertia == 1.0 and forced and spring == pytest.approx(100.0)
    bad = impact_parameters(load_config(), arm_stiffness=100.0, arm_law="admittance")
    with pytest.raises(ValueError, match=r"arm.law 'admittance' is not one of \('impedance', 'anchored', 'printed'\)"):
        racket_forcing(bad)
    with pytest.raises(ValueError, match="admittance"):
        contact_rhs(bad, np.zeros(4), 0.0, 0.0, 0.0)


# ------------------------------------------------------------- the contact itself


@pytest.mark.parametrize("law", ARM_LAWS)
def test_the_closed_form_contact_is_the_matrix_exponential_s(law):
    """Two solutions of the same linear contact, the modal closed form and the augmented
    matrix exponential (both from the law's coefficients: the law itself is checked against
    its written equation above)."""
    p, z0, A, w, phase = _batch(law)
    modal = contact_propagator(contact_modes(p), z0, A, w, p.contact_time, phase)
    expm = contact_propagator_expm(p, z0, A, w, p.contact_time, phase)
    scale = np.maximum(1.0, np.abs(expm))
    assert np.isfinite(modal).all()
    assert (np.abs(modal - expm) / scale).max() < 1e-9


@pytest.mark.parametrize("law", ARM_LAWS)
def test_the_closed_form_contact_solves_the_absolute_equations(law):
    """The relative-coordinate closed form against DOP853 on the absolute equations of
    MODEL 9 item 3 (contact_rhs, checked against the written law above), the reference
    ``x_u = A sin(w t + phase)``: a sign wrong in either shows here."""
    p, z0, A, w, phase = _batch(law, n=6)
    modal = contact_propagator(contact_modes(p), z0, A, w, p.contact_time, phase)
    for i in range(len(A)):
        pi = impact_parameters(
            law_config(law), arm_stiffness=float(p.arm_stiffness[i]), ball_mass=float(p.ball_mass[i])
        )

        def rhs(t, X, i=i, pi=pi):
            arg = w[i] * t + phase[i]
            x_u, v_u, a_u = A[i] * np.sin(arg), A[i] * w[i] * np.cos(arg), -A[i] * w[i] ** 2 * np.sin(arg)
            return contact_rhs(pi, X, x_u, v_u, a_u)

        x_u0, v_u0 = A[i] * np.sin(phase[i]), A[i] * w[i] * np.cos(phase[i])
        X0 = [x_u0 + z0[i, 0], x_u0 + z0[i, 1], v_u0 + z0[i, 2], v_u0 + z0[i, 3]]
        T = float(pi.contact_time)
        sol = solve_ivp(rhs, (0.0, T), X0, method="DOP853", rtol=1e-12, atol=1e-13)
        x_uT, v_uT = A[i] * np.sin(w[i] * T + phase[i]), A[i] * w[i] * np.cos(w[i] * T + phase[i])
        relative = sol.y[:, -1] - [x_uT, x_uT, v_uT, v_uT]
        np.testing.assert_allclose(modal[i], relative, rtol=1e-8, atol=1e-10)


def test_the_laws_move_the_racket_differently():
    """The check above can fail: the three laws give three different contacts (the
    anchored and printed racket leaves its reference, the impedance one far less)."""
    ends = {}
    for law in ARM_LAWS:
        p, z0, A, w, phase = _batch(law)
        ends[law] = contact_propagator(contact_modes(p), z0, A, w, p.contact_time, phase)
    for a, b in (("impedance", "anchored"), ("impedance", "printed"), ("anchored", "printed")):
        assert np.abs(ends[a][:, 1] - ends[b][:, 1]).max() > 1e-4, (a, b)


# ------------------------------------------------------------- in every engine


def _fixed_point_start(cfg, k_r=25.0, height=0.5):
    """A start near the law's own fixed point (A, phi, v_b), so 50 bounces stay on it."""
    p = impact_parameters(cfg, arm_stiffness=np.array([k_r]))
    c = control_parameters(cfg, target_height=np.array([height]))
    fp = solve_fixed_points(p, c)
    assert fp.converged.all()
    A, phi, _, v = fp.state[0]
    return (A * 1.01, phi, v), impact_parameters(cfg, arm_stiffness=k_r), control_parameters(cfg, target_height=height)


@pytest.mark.parametrize("law", ARM_LAWS)
@pytest.mark.parametrize("k_r", [25.0, 1025.0])
def test_map_and_fixed_contact_simulator_agree_under_each_law(law, k_r, map_matches_fixed_contact_simulator):
    """MODEL 9's check for every option: 50 bounces to 1e-7."""
    start, p, c = _fixed_point_start(law_config(law), k_r=k_r)
    map_matches_fixed_contact_simulator(p, c, start)


@pytest.mark.numba
@pytest.mark.parametrize("law", LAWS)
def test_the_compiled_map_runs_each_law_alike(law):
    from bbstudy.engines.fast import simulate_map_compiled

    cfg = law_config(law)
    rng = np.random.default_rng(9)
    n = 400
    p = impact_parameters(cfg, arm_stiffness=rng.choice([25.0, 300.0, 1025.0], n))
    c = control_parameters(cfg, target_height=rng.uniform(0.3, 2.0, n))
    start = start_state(rng.uniform(0.03, 0.3, n), rng.uniform(0.05, 0.5, n), rng.uniform(2.0, 6.0, n), p.ball_radius)
    ref = simulate_map(*start, 40, p, c)
    new = simulate_map_compiled(*start, 40, p, c)
    np.testing.assert_array_equal(new.status, ref.status)
    assert (ref.status[:, -1] == st.OK).sum() >= 50
    for name in ("amplitude", "omega", "apex", "x_b", "x_r", "v_b", "v_r"):
        np.testing.assert_allclose(getattr(new, name), getattr(ref, name), rtol=1e-12, atol=0.0, err_msg=name)
    impedance = simulate_map(*start, 40, impact_parameters(load_config(), arm_stiffness=p.arm_stiffness), c)
    both = (ref.status == st.OK) & (impedance.status == st.OK)
    assert np.nanmax(np.abs(ref.x_r - impedance.x_r)[both]) > 1e-4  # the law reached the kernel


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("limit", ["none", "velocity"])
def test_symbolic_map_and_jacobian_under_each_law(symbolic_map, law, limit, central_differences):
    """The generated variant (the law's racket forcing, with and without a cap) against the
    numpy map (values) and central differences (derivatives)."""
    more = ["actuator.limit=velocity", "actuator.max=1.0"] if limit == "velocity" else []
    cfg = law_config(law, *more)
    rng = np.random.default_rng(13)
    n = 300
    p = impact_parameters(cfg, arm_stiffness=rng.uniform(25.0, 1025.0, n), ball_mass=rng.uniform(0.01, 0.3, n))
    c = control_parameters(cfg, gain=rng.uniform(0.0, 0.3, n), target_height=rng.uniform(0.3, 2.0, n))
    assert c.limit == limit
    X = np.column_stack(
        [rng.uniform(0.05, 0.3, n), rng.uniform(0.05, 0.5, n), rng.uniform(0.4, 1.2, n), rng.uniform(2.5, 7.0, n)]
    )
    ref, code = reduced_map(X, p, c)
    sym, sym_code = symbolic_map.map(X, p, c, return_status=True)
    ok = code == st.OK
    assert ok.sum() >= 100
    np.testing.assert_array_equal(sym_code, code)
    np.testing.assert_allclose(sym[ok], ref[ok], rtol=1e-10, atol=1e-12)
    impedance = reduced_map(
        X, impact_parameters(load_config(), arm_stiffness=p.arm_stiffness, ball_mass=p.ball_mass), c
    )
    assert np.nanmax(np.abs(impedance[0] - ref)[ok]) > 1e-4  # the variant is not the impedance one
    J = symbolic_map.jacobian(X, p, c)
    J_fd = central_differences(X, p, c)
    if limit == "velocity":  # off the cap's kink, where the derivative is defined
        free = reduced_map(X, p, control_parameters(law_config(law), gain=c.gain, target_height=c.target_height))[0]
        bound = 1.0 * X[:, 2] / (2 * np.pi - X[:, 1])
        ok &= np.abs(free[:, 0] - bound) > 1e-3 * bound
    good = ok & np.isfinite(J_fd).all(axis=(1, 2)) & np.isfinite(J).all(axis=(1, 2))
    assert good.sum() >= 80
    err = np.linalg.norm(J[good] - J_fd[good], axis=(1, 2)) / np.linalg.norm(J_fd[good], axis=(1, 2))
    assert err.max() <= 1e-6


@pytest.mark.parametrize("law", LAWS)
def test_fixed_points_of_each_law_are_fixed_points_of_its_map(law):
    cfg = law_config(law)
    heights = np.array([0.3, 0.5, 1.0, 1.5])
    p = impact_parameters(cfg, arm_stiffness=np.full(heights.shape, 300.0))
    c = control_parameters(cfg, target_height=heights)
    fp = solve_fixed_points(p, c)
    assert fp.converged.all()
    nxt, code = reduced_map(fp.state, p, c)
    assert np.all(code == st.OK) and np.abs(nxt - fp.state).max() <= 1e-11
    A, phi, _, V = fp.state.T
    apex = A * np.sin(phi) + cfg["ball"]["radius"] + V * V / (2 * cfg["gravity"])
    np.testing.assert_allclose(apex, heights, rtol=1e-9)
    free = solve_fixed_points(impact_parameters(load_config(), arm_stiffness=p.arm_stiffness), c)
    assert np.abs(free.state[:, 0] - A).max() > 1e-4  # another law, another amplitude


# ------------------------------------------------------- scope and config errors


def test_the_matsuoka_loop_takes_the_arm_law():
    """The same arm in contact (MODEL 9 item 3): the loop's impact parameters carry the
    law, its stages read it and its calibration is not current under another law."""
    assert matsuoka_impact(law_config("printed")).arm_law == "printed"
    for rule in ("matsuoka_stability_shard", "matsuoka_calibration", "matsuoka_trajectories", "eigen_sweep"):
        assert stage_slice(law_config("printed"), rule)["arm"]["law"] == "printed"
    assert calibration_current(load_config()) and not calibration_current(law_config("anchored"))


@pytest.mark.parametrize("bad", ["admittance", "Impedance", "1", "null"])
def test_a_bad_arm_law_is_a_config_error_naming_the_key(bad):
    with pytest.raises(ConfigError) as info:
        load_config(overrides=[f"arm.law={bad}"])
    assert "arm.law" in str(info.value) and "impedance" in str(info.value)
